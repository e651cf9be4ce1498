/* The interface of _bulk.c: its structs and exported functions, written once. The C source
 * includes this file (the compiler checks every definition against its prototype) and
 * _cbulk.py passes the same text to cffi's cdef, so the Python declarations cannot drift from
 * the C ones. Plain declarations only (cffi's cdef reads them: no preprocessor lines). */

void bulk_volume(int nc, const int64_t *cells, int nb, const double *y, double *b,
                 const int64_t *dofs, const double *Dt, const double *detJ, const double *Jinv,
                 int add);
void bulk_facets(int nf, const int64_t *sel, const int32_t *mode, double wf, int nc_owned,
                 int nb, int nq, const double *y, double *b, double *bf, const int64_t *dofs,
                 const double *Tf, const int64_t *fnodes, const double *qw, const int64_t *fc,
                 const int64_t *flf, const int64_t *fo, const double *normal,
                 const double *length, const double *zk);
void mass_solve(int nc, const int64_t *cells, int nb, const double *b, double *out,
                const int64_t *dofs, const double *Minv, const double *inv_rho_detJ,
                const double *Winv);
void cells_lincomb(int nc, const int64_t *cells, double *out, const double *x0, const double *a,
                   const double *x1, const double *x2, const double *x3, const double *x4);
double cells_dot(int nc, const int64_t *cells, const double *x, const double *y);
void mass_energy(int nc_owned, int nb, const double *y, const int64_t *dofs, const double *M,
                 const double *rho_detJ, const double *W, double *energies);

typedef struct
{
    int nc_owned, ns;
    double *z, *y, *y0, *b, *R, *tmp;
    double *K[4];
    const double *Dt, *detJ, *Jinv, *Tf, *qw, *normal, *length, *zk;
    const int64_t *fnodes, *fc, *flf, *fo;
    const double *Minv, *inv_rho_detJ, *Winv;
} lts_data;

typedef struct
{
    int nc, nf, nhf, nhc, nrf;
    const int64_t *cells, *facets, *halo_fine, *halo_coarse, *reflux;
    const int32_t *modes;
} lts_cluster;
double lts_stage(const lts_data *d, const lts_cluster *c, int i, const double *ast, double af,
                 const double *ac, double wf, int phase);
double lts_reflux(const lts_data *d, const lts_cluster *c);
