/* Compiled aSDG tents: tabulation, assembly, structured block solve and trace update of a
 * chunk of independent tents in one call. The NumPy reference is ASDGSolver.solve
 * (solver.py); ctents.py documents the data layout and builds the reference tensors.
 *
 * Element matrices. On an affine spacetime tetrahedron with constant material every form of
 * forms/spacetime.py has a constant coefficient: a facet form is K0 (x) Mh_f, with K0 the 5x5
 * matrix that the FFCx kernel of the same form on DG P0 returns (|f| times the flux matrix)
 * and Mh_f[a][b] the mean of phi_a phi_b over reference facet f; the volume form is
 * |det J| sum_d (sum_k Jinv[d][k] A_k) (x) S_d, with A_k (5x5) from the FFCx kernel of the
 * volume form with P0 test and P1 trial functions on the reference tetrahedron and
 * S_d[a][b] = int phi_a dphi_b/dX_d. Dofs are node-major: dof = 5 node + component.
 *
 * Tent system. Tetrahedron j of a tent: D_j c_j + sum over its interior vertical facets of
 * C_jf c_i = r_j. C_jf only couples the dofs of the two tetrahedra on the shared facet (NF x NF
 * of ND x ND), and the tetrahedra around the pitched vertex form a ring (interior vertex) or a
 * chain (boundary vertex). The structured solve eliminates the blocks in ring order (block LU
 * of a block cyclic tridiagonal matrix, the fill confined to the last block row and column),
 * in O(m ND^3) instead of O((m ND)^3) for the dense system (solver = 2, kept for measurement
 * and as the fallback for patches that are neither a ring nor chains).
 *
 * NN (tetrahedron basis), NB (triangle basis = nodes per facet) and NM (monomials) are fixed
 * at compile time, one module per degree. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "_tents.h"

#ifndef NN
#error "compile with -DNN=<tet basis size> -DNB=<facet nodes> -DNM=<monomials>"
#endif
#define ND (5 * NN)
#define NF (5 * NB)
#define RUP8(n) (((n) + 7) / 8 * 8)
#define NDP RUP8(ND)      /* row stride of the diagonal blocks (SIMD-width rows) */
#define WC RUP8(NF + 1)   /* chain right-hand sides: r, coupling to the next */
#define WR RUP8(2 * NF + 1) /* ring: r, coupling to the next, fill column */
#define LDX WR
#define LDA (NDP + LDX) /* a diagonal block's row: its ND (padded NDP) columns, then its
                           right-hand sides, factored together */
#ifndef NBK
#define NBK 8 /* LU panel width (a multiple of 8: the trailing GEMM's columns start there) */
#endif
#ifndef NBS
#define NBS 4 /* block rows of the triangular solves (one GEMM row tile) */
#endif

typedef void (*tabulate_t)(double *, const double *, const double *, const double *,
                           const int *, const uint8_t *, void *);
typedef void (*dgetrf_t)(int *, int *, double *, int *, int *, int *);
typedef void (*dgetrs_t)(char *, int *, int *, double *, int *, int *, double *, int *, int *);
typedef void (*dgemm_t)(char *, char *, int *, int *, int *, double *, double *, int *, double *,
                        int *, double *, double *, int *);

/* form ids: the order of ctents.FORMS */
enum
{
    F_VOLUME,
    F_FRONT,
    F_BONDED,
    F_FREE,
    F_ABSORBING,
    F_SYMMETRY,
    F_CLAMPED,
    F_NEIGHBOUR,
    F_SLIP,
    F_SLIPNB,
    NFORMS
};

/* tent_ctx: _tents.h */

_Static_assert(NFORMS == 10, "form table size");

typedef struct
{
    int64_t cell;
    int k;
    double w[5]; /* equilibration of the five components (see scale_tet) */
    const double *X; /* (4, 3) */
    double J[9], Jinv[9], det;
    int nb[2];  /* tetrahedron across side s (vertical facet s + 1) in the tent, -1: none */
    int nbs[2]; /* the neighbour's side of that facet */
    double K0f[25], K0s[2][25], K0n[2][25], Ak[3][25];
} tet_t;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---------------------------------------------------------------- tabulation (FFCx) */

static void tab(const tent_ctx *ctx, int form, double *A, int size, const double *X,
                const double *c, int facet)
{
    static const uint8_t perm[2] = {0, 0};
    memset(A, 0, sizeof(double) * (size_t)size);
    ((tabulate_t)ctx->fn[form])(A, NULL, c, X, &facet, perm, NULL);
}

static void geometry(tet_t *t)
{
    const double *X = t->X;
    for (int i = 0; i < 3; ++i)     /* J[i][j] = X[j+1][i] - X[0][i] */
        for (int j = 0; j < 3; ++j)
            t->J[3 * i + j] = X[3 * (j + 1) + i] - X[i];
    const double *J = t->J;
    double c00 = J[4] * J[8] - J[5] * J[7], c01 = J[5] * J[6] - J[3] * J[8],
           c02 = J[3] * J[7] - J[4] * J[6];
    double det = J[0] * c00 + J[1] * c01 + J[2] * c02;
    double id = 1.0 / det;
    double *Ji = t->Jinv;
    Ji[0] = c00 * id;
    Ji[1] = (J[2] * J[7] - J[1] * J[8]) * id;
    Ji[2] = (J[1] * J[5] - J[2] * J[4]) * id;
    Ji[3] = c01 * id;
    Ji[4] = (J[0] * J[8] - J[2] * J[6]) * id;
    Ji[5] = (J[2] * J[3] - J[0] * J[5]) * id;
    Ji[6] = c02 * id;
    Ji[7] = (J[1] * J[6] - J[0] * J[7]) * id;
    Ji[8] = (J[0] * J[4] - J[1] * J[3]) * id;
    t->det = det;
}

/* the 5x5 matrices of one tetrahedron; the volume's A_k reused while the material repeats */
static void tabulate_tet(const tent_ctx *ctx, tet_t *t, double *vcache)
{
    static const double REF[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double *m = ctx->material + 3 * t->cell;
    double c[8] = {m[0], m[1], m[2], m[0], m[1], m[2], 0.0, 0.0};
    if (!(vcache[0] == m[0] && vcache[1] == m[1] && vcache[2] == m[2]))
    {
        double A[100]; /* (5, 4 nodes x 5): P0 test, P1 trial on the reference tetrahedron */
        tab(ctx, F_VOLUME, A, 100, REF, c, 0);
        for (int kk = 0; kk < 3; ++kk) /* d phi_{kk+1} / dX_kk = 1, |K_ref| = 1/6 */
            for (int i = 0; i < 5; ++i)
                for (int j = 0; j < 5; ++j)
                    vcache[3 + 25 * kk + 5 * i + j] = 6.0 * A[20 * i + 5 * (kk + 1) + j];
        vcache[0] = m[0], vcache[1] = m[1], vcache[2] = m[2];
    }
    memcpy(t->Ak, vcache + 3, sizeof(double) * 75);
    tab(ctx, F_FRONT, t->K0f, 25, t->X, c, 3);
    for (int s = 0; s < 2; ++s)
    {
        int lf = (t->k + s + 1) % 3;
        int64_t nbc = ctx->across[3 * t->cell + lf];
        int form = ctx->fform[3 * t->cell + lf];
        double cm[8];
        memcpy(cm, c, sizeof cm);
        if (nbc >= 0)
            memcpy(cm + 3, ctx->material + 3 * nbc, sizeof(double) * 3);
        if (form >= 0)
        {
            tab(ctx, form, t->K0s[s], 25, t->X, cm, s + 1);
            if (nbc >= 0)
                tab(ctx, F_NEIGHBOUR, t->K0n[s], 25, t->X, cm, s + 1);
            else
                memset(t->K0n[s], 0, sizeof(double) * 25);
            continue;
        }
        /* interface: mixed from its modes by tabulate_interface */
        memset(t->K0s[s], 0, sizeof(double) * 25);
        memset(t->K0n[s], 0, sizeof(double) * 25);
    }
}

/* interface facets of one tetrahedron with its modes (a_B, a_SL, a_S, slip sign) per side */
static void tabulate_interface(const tent_ctx *ctx, tet_t *t, const double *mode)
{
    const double *m = ctx->material + 3 * t->cell;
    for (int s = 0; s < 2; ++s)
    {
        int lf = (t->k + s + 1) % 3;
        if (ctx->fform[3 * t->cell + lf] >= 0)
            continue;
        int64_t nbc = ctx->across[3 * t->cell + lf];
        const double *w = mode + 4 * s;
        double cm[8] = {m[0], m[1], m[2], m[0], m[1], m[2], 0.0, 0.0};
        if (nbc >= 0)
            memcpy(cm + 3, ctx->material + 3 * nbc, sizeof(double) * 3);
        double K[25];
        if (w[0] != 0.0)
        {
            tab(ctx, F_BONDED, K, 25, t->X, cm, s + 1);
            for (int i = 0; i < 25; ++i)
                t->K0s[s][i] += w[0] * K[i];
            tab(ctx, F_NEIGHBOUR, K, 25, t->X, cm, s + 1);
            for (int i = 0; i < 25; ++i)
                t->K0n[s][i] += w[0] * K[i];
        }
        if (w[2] != 0.0)
        {
            tab(ctx, F_FREE, K, 25, t->X, cm, s + 1);
            for (int i = 0; i < 25; ++i)
                t->K0s[s][i] += w[2] * K[i];
        }
        if (w[1] != 0.0)
        {
            cm[6] = ctx->kfric[3 * t->cell + lf];
            cm[7] = w[3];
            tab(ctx, F_SLIP, K, 25, t->X, cm, s + 1);
            for (int i = 0; i < 25; ++i)
                t->K0s[s][i] += w[1] * K[i];
            tab(ctx, F_SLIPNB, K, 25, t->X, cm, s + 1);
            for (int i = 0; i < 25; ++i)
                t->K0n[s][i] += w[1] * K[i];
        }
    }
}

/* Symmetric diagonal scaling of every tent block, W S W with W = 1/sqrt(rho) on velocity
 * and sqrt(lambda + 2 mu) on stress dofs: in SI units the rows of a block differ by ~rho E
 * (~1e14 in rock, condition numbers ~1e15), and this makes every entry ~c/h, so that pivoting
 * and the block elimination see a balanced matrix. Every block entry is a reference number
 * times an entry [c][e] of a 5x5 coefficient matrix, so the scaling is applied to those
 * (w_c K[c][e] w_e, the neighbour's w_e in couplings); the solution is W x'. */
static void scale_tet(const tent_ctx *ctx, tet_t *t)
{
    const double *mt = ctx->material + 3 * t->cell;
    double wv = 1.0 / sqrt(mt[0]), ws = sqrt(mt[1] + 2.0 * mt[2]);
    for (int c = 0; c < 5; ++c)
        t->w[c] = c < 2 ? wv : ws;
}

static void scale5(double *K, const double *wr, const double *wc)
{
    for (int c = 0; c < 5; ++c)
        for (int e = 0; e < 5; ++e)
            K[5 * c + e] *= wr[c] * wc[e];
}

/* ---------------------------------------------------------------- assembly */

/* Reference tables expanded to block rows, built once per call: Sx[d][a][5b+e] = S_d[a][b],
 * Mx[f][a][5b+e] = Mh_f[a][b] (zero beyond ND), onf[a]: bit f set when node a is on facet f. */
typedef struct
{
    double Sx[3][NN][NDP];
    double Mx[4][NN][NDP];
    int onf[NN];
} rows_t;

static void expand_reference(const tent_ctx *ctx, rows_t *R)
{
    memset(R, 0, sizeof *R);
    for (int a = 0; a < NN; ++a)
        for (int b = 0; b < NN; ++b)
            for (int e = 0; e < 5; ++e)
            {
                for (int d = 0; d < 3; ++d)
                    R->Sx[d][a][5 * b + e] = ctx->S[(d * NN + a) * NN + b];
                for (int f = 0; f < 4; ++f)
                    R->Mx[f][a][5 * b + e] = ctx->Mh[(f * NN + a) * NN + b];
            }
    for (int f = 0; f < 4; ++f)
        for (int i = 0; i < NB; ++i)
            R->onf[ctx->fnodes[f * NB + i]] |= 1 << f;
}

/* A 5x5 matrix K expanded along a block row: Kx[c][5b+e] = sign K[c][e] */
static void expand5(const double *K, double sign, double Kx[5][NDP])
{
    for (int c = 0; c < 5; ++c)
    {
        for (int j = 0; j < ND; ++j)
            Kx[c][j] = sign * K[5 * c + j % 5];
        for (int j = ND; j < NDP; ++j)
            Kx[c][j] = 0.0;
    }
}

/* The diagonal block of a tetrahedron, one row at a time:
 * |det J| sum_d (sum_k Jinv[d][k] A_k) (x) S_d - K0f (x) Mh_3 + sum_s K0s[s] (x) Mh_{s+1},
 * the facet terms only on the rows of their facet's nodes. */
static void diagonal_block(const rows_t *R, const tet_t *t, double *restrict A)
{
    double C[3][25];
    double ad = fabs(t->det);
    for (int d = 0; d < 3; ++d)
        for (int i = 0; i < 25; ++i)
            C[d][i] = ad * (t->Jinv[3 * d] * t->Ak[0][i] + t->Jinv[3 * d + 1] * t->Ak[1][i] +
                            t->Jinv[3 * d + 2] * t->Ak[2][i]);
    double K[3][25];
    memcpy(K[0], t->K0f, sizeof K[0]);
    memcpy(K[1], t->K0s[0], sizeof K[1]);
    memcpy(K[2], t->K0s[1], sizeof K[2]);
    for (int d = 0; d < 3; ++d)
    {
        scale5(C[d], t->w, t->w);
        scale5(K[d], t->w, t->w);
    }
    double Cx[3][5][NDP], Kx[4][5][NDP];
    for (int d = 0; d < 3; ++d)
        expand5(C[d], 1.0, Cx[d]);
    expand5(K[0], -1.0, Kx[3]);
    expand5(K[1], 1.0, Kx[1]);
    expand5(K[2], 1.0, Kx[2]);
    for (int a = 0; a < NN; ++a)
        for (int c = 0; c < 5; ++c)
        {
            double *restrict row = A + (5 * a + c) * LDA;
            const double *s0 = R->Sx[0][a], *s1 = R->Sx[1][a], *s2 = R->Sx[2][a];
            for (int j = 0; j < NDP; ++j)
                row[j] = s0[j] * Cx[0][c][j] + s1[j] * Cx[1][c][j] + s2[j] * Cx[2][c][j];
            for (int f = 1; f < 4; ++f)
                if (R->onf[a] & (1 << f))
                {
                    const double *mf = R->Mx[f][a], *kf = Kx[f][c];
                    for (int j = 0; j < NDP; ++j)
                        row[j] += mf[j] * kf[j];
                }
        }
}

/* values at physical point y of tetrahedron u's basis functions on its facet side s */
static void facet_basis_at(const tent_ctx *ctx, const tet_t *u, int s, const double *y,
                           double *out)
{
    double d[3] = {y[0] - u->X[0], y[1] - u->X[1], y[2] - u->X[2]};
    double xi[3];
    for (int i = 0; i < 3; ++i)
        xi[i] = u->Jinv[3 * i] * d[0] + u->Jinv[3 * i + 1] * d[1] + u->Jinv[3 * i + 2] * d[2];
    double pw[3][8];
    for (int i = 0; i < 3; ++i)
    {
        pw[i][0] = 1.0;
        for (int q = 1; q < 8; ++q)
            pw[i][q] = pw[i][q - 1] * xi[i];
    }
    double mono[NM];
    for (int q = 0; q < NM; ++q)
    {
        const int32_t *e = ctx->mexp + 3 * q;
        mono[q] = pw[0][e[0]] * pw[1][e[1]] * pw[2][e[2]];
    }
    const int32_t *nodes = ctx->fnodes + NB * (s + 1);
    for (int j = 0; j < NB; ++j)
    {
        const double *cb = ctx->coef + NM * nodes[j];
        double v = 0.0;
        for (int q = 0; q < NM; ++q)
            v += cb[q] * mono[q];
        out[j] = v;
    }
}

/* coupling of tetrahedron t's side s to its neighbour u: (NF x NF), rows t's facet dofs,
 * columns u's facet dofs (both in their fnodes order): K0n (x) (Mh_f E), E the neighbour's
 * basis at t's facet nodes */
static void coupling(const tent_ctx *ctx, const tet_t *t, int s, const tet_t *u, int su,
                     double *restrict C)
{
    const int32_t *nodes = ctx->fnodes + NB * (s + 1);
    const double *M = ctx->Mh + NN * NN * (s + 1);
    double E[NB][NB], ME[NB][NB];
    for (int i = 0; i < NB; ++i)
    {
        const double *Xr = ctx->Xt + 3 * nodes[i];
        double y[3];
        for (int r = 0; r < 3; ++r)
            y[r] = t->X[r] + t->J[3 * r] * Xr[0] + t->J[3 * r + 1] * Xr[1] +
                   t->J[3 * r + 2] * Xr[2];
        facet_basis_at(ctx, u, su, y, E[i]);
    }
    for (int i = 0; i < NB; ++i)
        for (int j = 0; j < NB; ++j)
        {
            double v = 0.0;
            for (int l = 0; l < NB; ++l)
                v += M[NN * nodes[i] + nodes[l]] * E[l][j];
            ME[i][j] = v;
        }
    double K[25];
    memcpy(K, t->K0n[s], sizeof K);
    scale5(K, t->w, u->w);
    for (int i = 0; i < NB; ++i)
        for (int c = 0; c < 5; ++c)
            for (int j = 0; j < NB; ++j)
                for (int e = 0; e < 5; ++e)
                    C[(5 * i + c) * NF + 5 * j + e] = K[5 * c + e] * ME[i][j];
}

/* ---------------------------------------------------------------- dense kernels */

/* C (M x N) = [C +] alpha A B, A (M x K, ld lda), B's row k at B + (brow ? brow[k] : k) ldb,
 * N a multiple of 8. Register tiles of 4 rows x 16 columns in GCC/Clang vector types (the
 * target's SIMD width through -march=native); the K sums run in order, as a plain loop would. */
typedef double v8 __attribute__((vector_size(64)));

static inline v8 ld8(const double *p)
{
    v8 v;
    memcpy(&v, p, sizeof v);
    return v;
}

static inline void st8(double *p, v8 v, v8 acc, double alpha, int add)
{
    v8 o = alpha * acc;
    if (add)
        o += v;
    memcpy(p, &o, sizeof o);
}

static void gemm(int M, int N, int K, const double *restrict A, int lda, const double *restrict B,
                 int ldb, const int *restrict brow, double *restrict C, int ldc, double alpha,
                 int add)
{
#define BROW(k) (B + (size_t)(brow ? brow[k] : (k)) * ldb)
    int i = 0;
    for (; i + 4 <= M; i += 4)
    {
        const double *a0 = A + (size_t)i * lda, *a1 = a0 + lda, *a2 = a1 + lda, *a3 = a2 + lda;
        double *c0 = C + (size_t)i * ldc, *c1 = c0 + ldc, *c2 = c1 + ldc, *c3 = c2 + ldc;
        int j = 0;
        for (; j + 16 <= N; j += 16)
        {
            v8 s00 = {0}, s01 = {0}, s10 = {0}, s11 = {0}, s20 = {0}, s21 = {0}, s30 = {0},
               s31 = {0};
            for (int k = 0; k < K; ++k)
            {
                const double *b = BROW(k) + j;
                v8 b0 = ld8(b), b1 = ld8(b + 8);
                s00 += a0[k] * b0, s01 += a0[k] * b1, s10 += a1[k] * b0, s11 += a1[k] * b1;
                s20 += a2[k] * b0, s21 += a2[k] * b1, s30 += a3[k] * b0, s31 += a3[k] * b1;
            }
            st8(c0 + j, ld8(c0 + j), s00, alpha, add), st8(c0 + j + 8, ld8(c0 + j + 8), s01, alpha, add);
            st8(c1 + j, ld8(c1 + j), s10, alpha, add), st8(c1 + j + 8, ld8(c1 + j + 8), s11, alpha, add);
            st8(c2 + j, ld8(c2 + j), s20, alpha, add), st8(c2 + j + 8, ld8(c2 + j + 8), s21, alpha, add);
            st8(c3 + j, ld8(c3 + j), s30, alpha, add), st8(c3 + j + 8, ld8(c3 + j + 8), s31, alpha, add);
        }
        for (; j < N; j += 8)
        {
            v8 s0 = {0}, s1 = {0}, s2 = {0}, s3 = {0};
            for (int k = 0; k < K; ++k)
            {
                v8 b0 = ld8(BROW(k) + j);
                s0 += a0[k] * b0, s1 += a1[k] * b0, s2 += a2[k] * b0, s3 += a3[k] * b0;
            }
            st8(c0 + j, ld8(c0 + j), s0, alpha, add), st8(c1 + j, ld8(c1 + j), s1, alpha, add);
            st8(c2 + j, ld8(c2 + j), s2, alpha, add), st8(c3 + j, ld8(c3 + j), s3, alpha, add);
        }
    }
    for (; i < M; ++i)
    {
        const double *a0 = A + (size_t)i * lda;
        double *c0 = C + (size_t)i * ldc;
        for (int j = 0; j < N; j += 8)
        {
            v8 s0 = {0};
            for (int k = 0; k < K; ++k)
                s0 += a0[k] * ld8(BROW(k) + j);
            st8(c0 + j, ld8(c0 + j), s0, alpha, add);
        }
    }
#undef BROW
}

/* the same through BLAS dgemm (rows gathered first): row-major C = A B is column-major
 * C^T = B^T A^T, so no transposes */
static void gemm_blas(const tent_ctx *ctx, int M, int N, int K, const double *A, int lda,
                      const double *B, int ldb, const int *brow, double *C, int ldc,
                      double alpha, int add, double *work)
{
    if (brow)
    {
        for (int k = 0; k < K; ++k)
            memcpy(work + (size_t)k * N, B + (size_t)brow[k] * ldb, sizeof(double) * N);
        B = work;
        ldb = N;
    }
    char n = 'N';
    double beta = add ? 1.0 : 0.0;
    ((dgemm_t)ctx->dgemm)(&n, &n, &N, &M, &K, &alpha, (double *)B, &ldb, (double *)A, &lda,
                          &beta, C, &ldc);
}

static void mm(const tent_ctx *ctx, int M, int N, int K, const double *A, int lda,
               const double *B, int ldb, const int *brow, double *C, int ldc, double alpha,
               int add, double *work)
{
    if (ctx->solver == 1)
        gemm_blas(ctx, M, N, K, A, lda, B, ldb, brow, C, ldc, alpha, add, work);
    else
        gemm(M, N, K, A, lda, B, ldb, brow, C, ldc, alpha, add);
}

static inline void swap_rows(double *a, double *b, int n)
{
    for (int c = 0; c < n; ++c)
    {
        double t = a[c];
        a[c] = b[c];
        b[c] = t;
    }
}

/* In-place LU with partial pivoting of a diagonal block (ND x ND in rows of LDA, the
 * padding columns zero) carried through its right-hand sides: columns [NDP, ncol) of the rows
 * get P and L^{-1} as the factorisation proceeds, so that only the backward substitution
 * remains (the forward one runs in the trailing GEMMs, which are wide). LAPACK's
 * right-looking dgetrf: each panel of NBK columns is factored in a column-major copy
 * (contiguous columns: the pivot search, scaling and rank-1 updates run along them), its row
 * swaps applied to the other columns, then U12 = L11^{-1} A12 and one GEMM A22 -= L21 U12. */
static int lu_blocked(const tent_ctx *ctx, double *restrict A, int *restrict piv, int ncol,
                      double *work)
{
    double pan[NBK][NDP];
    for (int j0 = 0; j0 < ND; j0 += NBK)
    {
        int je = j0 + NBK < ND ? j0 + NBK : ND, jb = je - j0;
        for (int i = j0; i < ND; ++i)
            for (int c = 0; c < jb; ++c)
                pan[c][i] = A[i * LDA + j0 + c];
        for (int jj = 0; jj < jb; ++jj)
        {
            int j = j0 + jj;
            double *restrict col = pan[jj];
            /* the first row of largest |value| (as idamax): the max in four independent
             * chains (max is exact in any order), then a scan for its first row */
            double m4[4] = {0.0, 0.0, 0.0, 0.0};
            int i = j;
            for (; i + 4 <= ND; i += 4)
                for (int u = 0; u < 4; ++u)
                    m4[u] = fabs(col[i + u]) > m4[u] ? fabs(col[i + u]) : m4[u];
            for (; i < ND; ++i)
                m4[0] = fabs(col[i]) > m4[0] ? fabs(col[i]) : m4[0];
            double amax = m4[0];
            for (int u = 1; u < 4; ++u)
                amax = m4[u] > amax ? m4[u] : amax;
            int p = j;
            while (p < ND - 1 && fabs(col[p]) != amax)
                ++p;
            piv[j] = p;
            if (amax == 0.0)
                return -1;
            if (p != j)
                for (int c = 0; c < jb; ++c)
                {
                    double t = pan[c][j];
                    pan[c][j] = pan[c][p];
                    pan[c][p] = t;
                }
            double inv = 1.0 / col[j];
            for (int i = j + 1; i < ND; ++i)
                col[i] *= inv;
            for (int c = jj + 1; c < jb; ++c)
            {
                double *restrict cc = pan[c];
                double u = cc[j];
                for (int i = j + 1; i < ND; ++i)
                    cc[i] -= col[i] * u;
            }
        }
        for (int i = j0; i < ND; ++i)
            for (int c = 0; c < jb; ++c)
                A[i * LDA + j0 + c] = pan[c][i];
        for (int j = j0; j < je; ++j) /* the panel's swaps, in order, outside it */
            if (piv[j] != j)
            {
                swap_rows(A + j * LDA, A + piv[j] * LDA, j0);
                swap_rows(A + j * LDA + je, A + piv[j] * LDA + je, ncol - je);
            }
        /* U12 = L11^{-1} A12 (the last panel: only the right-hand sides), in column chunks
         * held in registers while the panel's rows go down; then A22 -= L21 U12 */
        int c0 = je;
        for (; c0 + 32 <= ncol; c0 += 32)
            for (int i = j0 + 1; i < je; ++i)
            {
                double *ri = A + i * LDA + c0;
                v8 a0 = ld8(ri), a1 = ld8(ri + 8), a2 = ld8(ri + 16), a3 = ld8(ri + 24);
                for (int k = j0; k < i; ++k)
                {
                    double l = A[i * LDA + k];
                    const double *rk = A + k * LDA + c0;
                    a0 -= l * ld8(rk), a1 -= l * ld8(rk + 8);
                    a2 -= l * ld8(rk + 16), a3 -= l * ld8(rk + 24);
                }
                memcpy(ri, &a0, sizeof a0), memcpy(ri + 8, &a1, sizeof a1);
                memcpy(ri + 16, &a2, sizeof a2), memcpy(ri + 24, &a3, sizeof a3);
            }
        for (int i = j0 + 1; i < je; ++i)
            for (int k = j0; k < i; ++k)
            {
                double l = A[i * LDA + k];
                const double *rk = A + k * LDA;
                double *ri = A + i * LDA;
                for (int c = c0; c < ncol; ++c)
                    ri[c] -= l * rk[c];
            }
        if (je < ND)
            mm(ctx, ND - je, ncol - je, je - j0, A + je * LDA + j0, LDA, A + j0 * LDA + je, LDA,
               NULL, A + je * LDA + je, LDA, -1.0, 1, work);
    }
    return 0;
}

/* B (ND x W, ld LDA, W a multiple of 8) := U^{-1} B with lu_blocked's U: blocks of NBS rows
 * from the bottom, the part above the diagonal block by GEMM */
static void lu_back_blocked(const tent_ctx *ctx, const double *restrict A, double *restrict B,
                            int W, double *work)
{
    for (int i0 = (ND - 1) / NBS * NBS; i0 >= 0; i0 -= NBS)
    {
        int ie = i0 + NBS < ND ? i0 + NBS : ND;
        if (ie < ND)
            mm(ctx, ie - i0, W, ND - ie, A + i0 * LDA + ie, LDA, B + ie * LDA, LDA, NULL,
               B + i0 * LDA, LDA, -1.0, 1, work);
        for (int i = ie - 1; i >= i0; --i)
        {
            for (int k = i + 1; k < ie; ++k)
            {
                double u = A[i * LDA + k];
                for (int c = 0; c < W; ++c)
                    B[i * LDA + c] -= u * B[k * LDA + c];
            }
            double d = 1.0 / A[i * LDA + i];
            for (int c = 0; c < W; ++c)
                B[i * LDA + c] *= d;
        }
    }
}

/* one right-hand side (ld 1) with lu_blocked's factors */
static void lu_solve_vec(const double *restrict A, const int *restrict piv, double *restrict b)
{
    for (int j = 0; j < ND; ++j)
        if (piv[j] != j)
        {
            double t = b[j];
            b[j] = b[piv[j]];
            b[piv[j]] = t;
        }
    for (int i = 1; i < ND; ++i)
    {
        double v = b[i];
        for (int k = 0; k < i; ++k)
            v -= A[i * LDA + k] * b[k];
        b[i] = v;
    }
    for (int i = ND - 1; i >= 0; --i)
    {
        double v = b[i];
        for (int k = i + 1; k < ND; ++k)
            v -= A[i * LDA + k] * b[k];
        b[i] = v / A[i * LDA + i];
    }
}

/* generic unblocked LU and solve (row-major n x n, ld n): the dense fallback */
static int lu_factor(int n, double *restrict A, int *restrict piv)
{
    for (int j = 0; j < n; ++j)
    {
        int p = j;
        double amax = fabs(A[(size_t)j * n + j]);
        for (int i = j + 1; i < n; ++i)
        {
            double a = fabs(A[(size_t)i * n + j]);
            if (a > amax)
                amax = a, p = i;
        }
        piv[j] = p;
        if (amax == 0.0)
            return -1;
        if (p != j)
            swap_rows(A + (size_t)j * n, A + (size_t)p * n, n);
        double inv = 1.0 / A[(size_t)j * n + j];
        const double *restrict rowj = A + (size_t)j * n;
        for (int i = j + 1; i < n; ++i)
        {
            double *restrict rowi = A + (size_t)i * n;
            double l = rowi[j] * inv;
            rowi[j] = l;
            if (l != 0.0)
                for (int c = j + 1; c < n; ++c)
                    rowi[c] -= l * rowj[c];
        }
    }
    return 0;
}

static void lu_solve1(int n, const double *restrict A, const int *restrict piv, double *restrict b)
{
    for (int j = 0; j < n; ++j)
        if (piv[j] != j)
        {
            double t = b[j];
            b[j] = b[piv[j]];
            b[piv[j]] = t;
        }
    for (int i = 1; i < n; ++i)
    {
        double v = b[i];
        for (int k = 0; k < i; ++k)
            v -= A[(size_t)i * n + k] * b[k];
        b[i] = v;
    }
    for (int i = n - 1; i >= 0; --i)
    {
        double v = b[i];
        for (int k = i + 1; k < n; ++k)
            v -= A[(size_t)i * n + k] * b[k];
        b[i] = v / A[(size_t)i * n + i];
    }
}

/* The block factor and solve: hand-written (the right-hand sides [NDP, ncol) of the rows
 * forward-substituted during the factorisation), or LAPACK, where the row-major block is its
 * transpose in column-major order: factor that and solve with trans = 'T' (B transposed and
 * back). */
static int factor(const tent_ctx *ctx, double *A, int *piv, int ncol, double *work)
{
    if (ctx->solver != 1)
        return lu_blocked(ctx, A, piv, ncol, work);
    int n = ND, lda = LDA, info = 0;
    ((dgetrf_t)ctx->dgetrf)(&n, &n, A, &lda, piv, &info);
    return info == 0 ? 0 : -1;
}

static void lapack_solve(const tent_ctx *ctx, double *A, int *piv, double *B, int ncol, int ldb,
                         double *work)
{
    for (int i = 0; i < ND; ++i)
        for (int c = 0; c < ncol; ++c)
            work[(size_t)c * ND + i] = B[(size_t)i * ldb + c];
    char tr = 'T';
    int n = ND, lda = LDA, ldw = ND, info = 0;
    ((dgetrs_t)ctx->dgetrs)(&tr, &n, &ncol, A, &lda, piv, work, &ldw, &info);
    for (int i = 0; i < ND; ++i)
        for (int c = 0; c < ncol; ++c)
            B[(size_t)i * ldb + c] = work[(size_t)c * ND + i];
}

/* after factor: the block's right-hand sides (W columns from NDP) := D^{-1} (their input) */
static void solve_block(const tent_ctx *ctx, double *A, int *piv, int W, double *work)
{
    if (ctx->solver == 1)
        lapack_solve(ctx, A, piv, A + NDP, W, LDA, work);
    else
        lu_back_blocked(ctx, A, A + NDP, W, work);
}

static void solve_vec(const tent_ctx *ctx, double *A, int *piv, double *b, double *work)
{
    if (ctx->solver == 1)
        lapack_solve(ctx, A, piv, b, 1, 1, work);
    else
        lu_solve_vec(A, piv, b);
}

/* ---------------------------------------------------------------- tent solve */

typedef struct
{
    double *D; /* (m, ND, LDA) diagonal blocks (overwritten by their LU) and their eliminated
                  right-hand sides X = D^{-1} [r | U | F] (columns NDP + [0, LDX)) */
    double *r; /* (m, ND) right-hand sides, then solutions */
    double *C; /* (m, 2, NF, NF) couplings per side */
    int *piv;    /* (m, ND) */
    double *big; /* dense fallback (m ND)^2, or NULL */
    int *bigpiv;
    double *work; /* BLAS gathers, LAPACK transposes: (NDP, LDX) */
} work_t;

static void fdofs_of(const tent_ctx *ctx, int s, int *out)
{
    const int32_t *nodes = ctx->fnodes + NB * (s + 1);
    for (int i = 0; i < NB; ++i)
        for (int c = 0; c < 5; ++c)
            out[5 * i + c] = 5 * nodes[i] + c;
}

/* T[rt[i]][ct[j]] -= P[i][j] (P: NF x NF, ld ldp; T: ld LDA); ct holds runs of a node's
 * five dofs, so the columns go five at a time */
static void scatter_sub(double *restrict T, const int *rt, const int *ct, const double *restrict P,
                        int ldp)
{
    for (int i = 0; i < NF; ++i)
    {
        double *row = T + rt[i] * LDA;
        const double *pi = P + i * ldp;
        for (int jn = 0; jn < NB; ++jn)
        {
            double *t = row + ct[5 * jn];
            const double *q = pi + 5 * jn;
            for (int e = 0; e < 5; ++e)
                t[e] -= q[e];
        }
    }
}

/* One ring (ring = 1) or chain of tetrahedra ord[0..m-1]: side pf[q] faces q - 1 (ring: q = 0
 * faces m - 1), side nx[q] faces q + 1. Block q's right-hand sides X = [r | U | F] (U: the
 * coupling to q + 1, F: the ring's fill column, coupling to m - 1) are solved with q's block
 * and eliminated from row q + 1 (through its coupling L to q) and from the last row (its fill
 * G). Solutions overwrite w->r. */
static int solve_component(const tent_ctx *ctx, work_t *w, int m, const int *ord, const int *pf,
                           const int *nx, int ring)
{
    int fd[2][NF];
    fdofs_of(ctx, 0, fd[0]);
    fdofs_of(ctx, 1, fd[1]);
    const int W = ring ? WR : WC;
    double P[NF * LDX], PG[NF * LDX];
    double Ft[NF * NF], Gt[NF * NF];
    const int last = ord[m - 1];
    const int *Clast = fd[nx[m - 1]]; /* the last tetrahedron's dofs on its facet with 0 */
    double *Dl = w->D + (size_t)last * ND * LDA, *rl = w->r + (size_t)last * ND;
    if (ring)
    {
        memcpy(Ft, w->C + ((size_t)ord[0] * 2 + pf[0]) * NF * NF, sizeof Ft);
        memcpy(Gt, w->C + ((size_t)last * 2 + nx[m - 1]) * NF * NF, sizeof Gt);
    }
    for (int q = 0; q + 1 < m; ++q)
    {
        int t = ord[q], t1 = ord[q + 1];
        double *Dq = w->D + (size_t)t * ND * LDA;
        int *pv = w->piv + (size_t)t * ND;
        double *X = Dq + NDP; /* ld LDA */
        for (int i = 0; i < ND; ++i)
            memset(X + i * LDA, 0, sizeof(double) * LDX);
        const double *rq = w->r + (size_t)t * ND;
        for (int i = 0; i < ND; ++i)
            X[i * LDA] = rq[i];
        const double *U = w->C + ((size_t)t * 2 + nx[q]) * NF * NF;
        const int *Ur = fd[nx[q]];
        for (int i = 0; i < NF; ++i)
            memcpy(X + Ur[i] * LDA + 1, U + i * NF, sizeof(double) * NF);
        if (ring)
        {
            const int *Fr = fd[pf[q]];
            for (int i = 0; i < NF; ++i)
                memcpy(X + Fr[i] * LDA + 1 + NF, Ft + i * NF, sizeof(double) * NF);
        }
        if (factor(ctx, Dq, pv, NDP + W, w->work))
            return -2;
        solve_block(ctx, Dq, pv, W, w->work);
        /* row q + 1: its coupling L to q (rows: q+1's side pf, columns: q's side nx) */
        const double *L = w->C + ((size_t)t1 * 2 + pf[q + 1]) * NF * NF;
        const int *Lr = fd[pf[q + 1]], *Lc = fd[nx[q]];
        double *D1 = w->D + (size_t)t1 * ND * LDA, *r1 = w->r + (size_t)t1 * ND;
        mm(ctx, NF, W, NF, L, NF, X, LDA, Lc, P, LDX, 1.0, 0, w->work);
        for (int i = 0; i < NF; ++i)
            r1[Lr[i]] -= P[i * LDX];
        /* U's columns are q+1's dofs on the same facet: rows and columns Lr */
        scatter_sub(D1, Lr, Lr, P + 1, LDX);
        if (!ring)
            continue;
        /* the last row: its fill Gt couples to q's side pf[q] */
        mm(ctx, NF, W, NF, Gt, NF, X, LDA, fd[pf[q]], PG, LDX, 1.0, 0, w->work);
        for (int i = 0; i < NF; ++i)
            rl[Clast[i]] -= PG[i * LDX];
        scatter_sub(Dl, Clast, Clast, PG + 1 + NF, LDX);
        if (q + 2 < m)
            for (int i = 0; i < NF; ++i)
                for (int j = 0; j < NF; ++j)
                {
                    Ft[i * NF + j] = -P[i * LDX + 1 + NF + j];
                    Gt[i * NF + j] = -PG[i * LDX + 1 + j];
                }
        else /* q + 1 is the last: L's fill column and Gt's coupling through U */
        {
            scatter_sub(Dl, Lr, Clast, P + 1 + NF, LDX);
            scatter_sub(Dl, Clast, Lr, PG + 1, LDX);
        }
    }
    int *pl = w->piv + (size_t)last * ND;
    if (factor(ctx, Dl, pl, NDP, w->work))
        return -2;
    solve_vec(ctx, Dl, pl, rl, w->work);
    for (int q = m - 2; q >= 0; --q)
    {
        int t = ord[q], t1 = ord[q + 1];
        const double *X = w->D + (size_t)t * ND * LDA + NDP;
        const double *x1 = w->r + (size_t)t1 * ND;
        const int *Uc = fd[pf[q + 1]];
        double *xq = w->r + (size_t)t * ND;
        double u[2 * NF];
        for (int j = 0; j < NF; ++j)
        {
            u[j] = x1[Uc[j]];
            u[NF + j] = ring ? rl[Clast[j]] : 0.0;
        }
        /* x = X[:, 0] - X[:, 1:] u, with 8 partial sums (a fixed order: no dependence on
         * the compiler) so that the dot products vectorise */
        const int nu = ring ? 2 * NF : NF;
        double uu[LDX] = {0};
        memcpy(uu + 1, u, sizeof(double) * nu);
        for (int i = 0; i < ND; ++i)
        {
            const double *xi = X + i * LDA;
            v8 acc = {0};
            for (int j = 0; j < LDX; j += 8)
                acc += ld8(xi + j) * ld8(uu + j);
            double v = 0.0;
            for (int c = 0; c < 8; ++c)
                v += acc[c];
            xq[i] = xi[0] - v;
        }
    }
    return 0;
}

/* the whole tent as one dense system (tetrahedra in tent order) */
static int solve_dense(const tent_ctx *ctx, work_t *w, int m, const tet_t *tets)
{
    int n = m * ND;
    double *S = w->big;
    memset(S, 0, sizeof(double) * (size_t)n * n);
    int fd[2][NF];
    fdofs_of(ctx, 0, fd[0]);
    fdofs_of(ctx, 1, fd[1]);
    for (int j = 0; j < m; ++j)
    {
        for (int i = 0; i < ND; ++i)
            memcpy(S + ((size_t)j * ND + i) * n + (size_t)j * ND,
                   w->D + ((size_t)j * ND + i) * LDA, sizeof(double) * ND);
        for (int s = 0; s < 2; ++s)
        {
            int u = tets[j].nb[s];
            if (u < 0)
                continue;
            const double *C = w->C + ((size_t)j * 2 + s) * NF * NF;
            const int *rr = fd[s], *cc = fd[tets[j].nbs[s]];
            for (int a = 0; a < NF; ++a)
                for (int b = 0; b < NF; ++b)
                    S[((size_t)j * ND + rr[a]) * n + (size_t)u * ND + cc[b]] += C[a * NF + b];
        }
    }
    if (ctx->dgetrf)
    {
        int info = 0;
        ((dgetrf_t)ctx->dgetrf)(&n, &n, S, &n, w->bigpiv, &info);
        if (info)
            return -2;
        char tr = 'T';
        int one = 1;
        ((dgetrs_t)ctx->dgetrs)(&tr, &n, &one, S, &n, w->bigpiv, w->r, &n, &info);
        return 0;
    }
    if (lu_factor(n, S, w->bigpiv))
        return -2;
    lu_solve1(n, S, w->bigpiv, w->r);
    return 0;
}

/* ring or chain order of a tent; 0: ok, 1: neither (use the dense solve) */
static int order_tent(int m, const tet_t *tets, int *ord, int *pf, int *nx, int *comp_start,
                      int *ring, int *ncomp)
{
    char seen[1024];
    if (m > 1024)
        return 1;
    memset(seen, 0, (size_t)m);
    int n = 0, nc = 0;
    for (int pass = 0; pass < 2; ++pass)
        for (int i = 0; i < m; ++i)
        {
            if (seen[i])
                continue;
            int s0;
            if (pass == 0)
            { /* chains start at a tetrahedron with a boundary side */
                if (tets[i].nb[0] >= 0 && tets[i].nb[1] >= 0)
                    continue;
                s0 = tets[i].nb[0] < 0 ? 0 : 1;
            }
            else
                s0 = 0;
            comp_start[nc] = n;
            ring[nc] = pass;
            int cur = i, side = s0;
            for (;;)
            {
                seen[cur] = 1;
                ord[n] = cur;
                pf[n] = side;
                nx[n] = 1 - side;
                ++n;
                int nxt = tets[cur].nb[1 - side];
                if (nxt < 0)
                    break;
                int back = tets[cur].nbs[1 - side];
                if (nxt == i && pass == 1)
                {
                    if (back != s0)
                        return 1;
                    break;
                }
                if (seen[nxt] || tets[nxt].nb[back] != cur)
                    return 1;
                cur = nxt;
                side = back;
            }
            if (pass == 1 && n - comp_start[nc] < 3)
                return 1;
            ++nc;
        }
    comp_start[nc] = n;
    *ncomp = nc;
    return n == m ? 0 : 1;
}

/* Solve ntent tents: tent i is tetrahedra tent_ptr[i] .. tent_ptr[i+1] - 1 (cell, local index
 * of the pitched vertex, coordinates (4, 3)). trace: (nc, NB, 5) stored traces; rhs_extra
 * (ne, ND) or NULL: data terms added to the right-hand side; modes (ne, 2, 4) or NULL:
 * interface modes per vertical side. Writes sol (ne, ND) and trace_out (ne, NB, 5), the new
 * traces; adds tabulation, assembly and solve seconds to timers[0..2]. Returns 0, or -1 (a
 * facet's neighbour is not in its tent), -2 (singular block), -3 (out of memory). */
int tent_chunk(const tent_ctx *ctx, int ntent, const int64_t *tent_ptr, const int64_t *cell,
               const int32_t *kloc, const double *coords, const double *trace,
               const double *rhs_extra, const double *modes, double *sol, double *trace_out,
               double *timers)
{
    int mmax = 0;
    for (int i = 0; i < ntent; ++i)
    {
        int m = (int)(tent_ptr[i + 1] - tent_ptr[i]);
        if (m > mmax)
            mmax = m;
    }
    if (mmax == 0)
        return 0;
    work_t w;
    tet_t *tets = malloc(sizeof(tet_t) * (size_t)mmax);
    w.D = calloc((size_t)mmax * ND * LDA, sizeof(double)); /* padding stays 0 */
    w.r = malloc(sizeof(double) * (size_t)mmax * ND);
    w.C = malloc(sizeof(double) * (size_t)mmax * 2 * NF * NF);
    w.piv = malloc(sizeof(int) * (size_t)mmax * ND);
    w.work = malloc(sizeof(double) * (size_t)NDP * LDX);
    w.big = NULL;
    w.bigpiv = NULL;
    int *ord = malloc(sizeof(int) * (size_t)(5 * mmax + 2));
    int status = 0;
    rows_t *R = NULL;
    if (!tets || !w.D || !w.r || !w.C || !w.piv || !w.work || !ord)
    {
        status = -3;
        goto done;
    }
    int *pf = ord + mmax, *nx = pf + mmax, *cstart = nx + mmax, *ring = cstart + mmax + 1;
    R = malloc(sizeof(rows_t));
    if (!R)
    {
        status = -3;
        goto done;
    }
    expand_reference(ctx, R);
    double vcache[78] = {NAN};
    double t_tab = 0.0, t_asm = 0.0, t_sol = 0.0;
    for (int it = 0; it < ntent && status == 0; ++it)
    {
        int64_t e0 = tent_ptr[it];
        int m = (int)(tent_ptr[it + 1] - e0);
        double c0 = now();
        for (int j = 0; j < m; ++j)
        {
            tet_t *t = tets + j;
            t->cell = cell[e0 + j];
            t->k = kloc[e0 + j];
            t->X = coords + 12 * (e0 + j);
            geometry(t);
            scale_tet(ctx, t);
            tabulate_tet(ctx, t, vcache);
            if (modes)
                tabulate_interface(ctx, t, modes + 8 * (e0 + j));
        }
        double c1 = now();
        /* neighbours in the tent and the side they share */
        for (int j = 0; j < m; ++j)
        {
            tet_t *t = tets + j;
            const int64_t *cj = ctx->cells + 3 * t->cell;
            for (int s = 0; s < 2; ++s)
            {
                int lf = (t->k + s + 1) % 3;
                int64_t nbc = ctx->across[3 * t->cell + lf];
                t->nb[s] = -1;
                t->nbs[s] = 0;
                if (nbc < 0)
                    continue;
                int u = -1;
                for (int i = 0; i < m; ++i)
                    if (tets[i].cell == nbc)
                        u = i;
                if (u < 0)
                    status = -1;
                if (u < 0)
                    break;
                /* side s is over edge (v, w): w = b (s = 0) or a (s = 1) */
                int64_t wv = cj[(t->k + 2 - s) % 3];
                const int64_t *cu = ctx->cells + 3 * nbc;
                int ku = tets[u].k;
                t->nb[s] = u;
                t->nbs[s] = cu[(ku + 2) % 3] == wv ? 0 : 1;
            }
        }
        if (status)
            break;
        for (int j = 0; j < m; ++j)
        {
            const tet_t *t = tets + j;
            double *D = w.D + (size_t)j * ND * LDA, *r = w.r + (size_t)j * ND;
            diagonal_block(R, t, D);
            for (int s = 0; s < 2; ++s)
            {
                if (t->nb[s] >= 0)
                    coupling(ctx, t, s, tets + t->nb[s], t->nbs[s],
                             w.C + ((size_t)j * 2 + s) * NF * NF);
            }
            /* r = -(K0f (x) Mh_3) P[k] trace + extra */
            double cp[NN][5];
            const double *Pk = ctx->P + (size_t)t->k * NN * NB;
            const double *tr = trace + (size_t)t->cell * NB * 5;
            for (int a = 0; a < NN; ++a)
                for (int c = 0; c < 5; ++c)
                {
                    double v = 0.0;
                    for (int n = 0; n < NB; ++n)
                        v += Pk[a * NB + n] * tr[5 * n + c];
                    cp[a][c] = v;
                }
            const int32_t *bn = ctx->fnodes + 3 * NB;
            const double *M3 = ctx->Mh + 3 * NN * NN;
            for (int i = 0; i < ND; ++i)
                r[i] = rhs_extra ? rhs_extra[(size_t)(e0 + j) * ND + i] : 0.0;
            for (int i = 0; i < NB; ++i)
            {
                int a = bn[i];
                for (int c = 0; c < 5; ++c)
                {
                    double v = 0.0;
                    for (int l = 0; l < NB; ++l)
                    {
                        int b = bn[l];
                        double mab = M3[NN * a + b];
                        for (int e = 0; e < 5; ++e)
                            v += t->K0f[5 * c + e] * mab * cp[b][e];
                    }
                    r[5 * a + c] -= v;
                }
            }
            for (int i = 0; i < ND; ++i)
                r[i] *= t->w[i % 5];
        }
        double c2 = now();
        int ncomp = 0;
        int dense = ctx->solver == 2 ||
                    order_tent(m, tets, ord, pf, nx, cstart, ring, &ncomp) != 0;
        if (dense)
        {
            if (!w.big)
            {
                w.big = malloc(sizeof(double) * (size_t)mmax * mmax * ND * ND);
                w.bigpiv = malloc(sizeof(int) * (size_t)mmax * ND);
                if (!w.big || !w.bigpiv)
                {
                    status = -3;
                    break;
                }
            }
            status = solve_dense(ctx, &w, m, tets);
        }
        else
            for (int c = 0; c < ncomp && status == 0; ++c)
                status = solve_component(ctx, &w, cstart[c + 1] - cstart[c], ord + cstart[c],
                                         pf + cstart[c], nx + cstart[c], ring[c]);
        for (int j = 0; j < m; ++j)
        {
            double *x = w.r + (size_t)j * ND;
            for (int i = 0; i < ND; ++i) /* back from the equilibrated unknowns */
                x[i] *= tets[j].w[i % 5];
            memcpy(sol + (size_t)(e0 + j) * ND, x, sizeof(double) * ND);
            const double *Qk = ctx->Q + (size_t)tets[j].k * NB * NN;
            double *to = trace_out + (size_t)(e0 + j) * NB * 5;
            for (int n = 0; n < NB; ++n)
                for (int c = 0; c < 5; ++c)
                {
                    double v = 0.0;
                    for (int a = 0; a < NN; ++a)
                        v += Qk[n * NN + a] * x[5 * a + c];
                    to[5 * n + c] = v;
                }
        }
        double c3 = now();
        t_tab += c1 - c0;
        t_asm += c2 - c1;
        t_sol += c3 - c2;
    }
    if (timers)
    {
        timers[0] += t_tab;
        timers[1] += t_asm;
        timers[2] += t_sol;
    }
done:
    free(tets);
    free(w.D);
    free(w.r);
    free(w.C);
    free(w.piv);
    free(w.work);
    free(w.big);
    free(w.bigpiv);
    free(ord);
    free(R);
    return status;
}
