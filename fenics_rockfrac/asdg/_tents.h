/* The interface of _tents.c: the context struct and the exported function, written once.
 * The C source includes this file (the compiler checks tent_chunk against its prototype) and
 * ctents.py passes the same text to cffi's cdef, so the Python declarations cannot drift from
 * the C ones. Plain declarations only (cffi's cdef reads them: no preprocessor lines). */

typedef struct
{
    const double *x;        /* (nv, 2) vertex coordinates */
    const int64_t *cells;   /* (nc, 3) */
    const int64_t *across;  /* (nc, 3) cell across local edge e (opposite vertex e), -1 */
    const int32_t *fform;   /* (nc, 3) self form of the edge; -1: interface (modes) */
    const double *material; /* (nc, 3) rho, lambda, mu */
    const double *kfric;    /* (nc, 3) interface friction k */
    const double *S;        /* (3, NN, NN) */
    const double *Mh;       /* (4, NN, NN) */
    const int32_t *fnodes;  /* (4, NB) nodes on reference facet f */
    const double *P;        /* (3, NN, NB) stored trace -> tetrahedron nodes, per local k */
    const double *Q;        /* (3, NB, NN) tetrahedron -> trace on its top facet */
    const double *Xt;       /* (NN, 3) reference nodes */
    const double *coef;     /* (NN, NM) basis b = sum_m coef[b][m] monomial m */
    const int32_t *mexp;    /* (NM, 3) monomial exponents */
    uintptr_t fn[10];       /* FFCx tabulate_tensor_float64 of the forms */
    uintptr_t dgetrf, dgetrs, dgemm;
    int solver; /* 0: structured, hand-written kernels; 1: structured, LAPACK/BLAS; 2: dense */
} tent_ctx;

int tent_chunk(const tent_ctx *ctx, int ntent, const int64_t *tent_ptr, const int64_t *cell,
               const int32_t *kloc, const double *coords, const double *trace,
               const double *rhs_extra, const double *modes, double *sol, double *trace_out,
               double *timers);
