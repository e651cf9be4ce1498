/* Bulk DG kernels on affine triangles: volume terms + bonded interior fluxes, and the
 * reference-structured mass (solve, energies). A transcription of the NumPy reference in
 * bulk.py / mass.py; see there for the layout. Cell dofs: v (nb x 2) then sigma (nb x 3: xx, xy,
 * yy), node-major. Inside a cell the kernels work on component-major copies (y[k][i]) so that
 * every inner loop is a contiguous axpy over basis functions (vectorisable without
 * reassociating sums, so results do not depend on the compiler's vector width).
 *
 * NB (scalar basis size) and NQ (facet Gauss points) are fixed at compile time, one module per
 * degree, so that every loop has a constant trip count. */
#include <stdint.h>
#include <string.h>

#include "_bulk.h"

#ifndef NB
#error "compile with -DNB=<basis size> -DNQ=<facet points>"
#endif
#define ND (5 * NB)

/* Cell c's dofs: dofs[c*ND + k], or c*ND + k when dofs == NULL (contiguous DG layout). */
#define DOF(dofs, c, k) ((dofs) ? (dofs)[(int64_t)(c) * ND + (k)] : (int64_t)(c) * ND + (k))

/* node-major cell values -> component-major out[5][NB] */
static inline void load_cell(const double *y, const int64_t *dofs, int64_t c, double out[5][NB])
{
    if (!dofs)
    {
        const double *p = y + c * ND;
        for (int i = 0; i < NB; ++i)
        {
            out[0][i] = p[2 * i];
            out[1][i] = p[2 * i + 1];
            out[2][i] = p[2 * NB + 3 * i];
            out[3][i] = p[2 * NB + 3 * i + 1];
            out[4][i] = p[2 * NB + 3 * i + 2];
        }
        return;
    }
    for (int i = 0; i < NB; ++i)
    {
        out[0][i] = y[DOF(dofs, c, 2 * i)];
        out[1][i] = y[DOF(dofs, c, 2 * i + 1)];
        out[2][i] = y[DOF(dofs, c, 2 * NB + 3 * i)];
        out[3][i] = y[DOF(dofs, c, 2 * NB + 3 * i + 1)];
        out[4][i] = y[DOF(dofs, c, 2 * NB + 3 * i + 2)];
    }
}

static inline void put_cell(double *b, const int64_t *dofs, int64_t c, double r[5][NB], int add)
{
    if (!dofs)
    {
        double *p = b + c * ND;
        if (add)
            for (int i = 0; i < NB; ++i)
            {
                p[2 * i] += r[0][i];
                p[2 * i + 1] += r[1][i];
                p[2 * NB + 3 * i] += r[2][i];
                p[2 * NB + 3 * i + 1] += r[3][i];
                p[2 * NB + 3 * i + 2] += r[4][i];
            }
        else
            for (int i = 0; i < NB; ++i)
            {
                p[2 * i] = r[0][i];
                p[2 * i + 1] = r[1][i];
                p[2 * NB + 3 * i] = r[2][i];
                p[2 * NB + 3 * i + 1] = r[3][i];
                p[2 * NB + 3 * i + 2] = r[4][i];
            }
        return;
    }
    for (int i = 0; i < NB; ++i)
        for (int k = 0; k < 5; ++k)
        {
            const int loc = k < 2 ? 2 * i + k : 2 * NB + 3 * i + (k - 2);
            double *t = b + DOF(dofs, c, loc);
            *t = add ? *t + r[k][i] : r[k][i];
        }
}

/* The j-th cell of a subset: cells[j], or j when cells == NULL (the first n cells). Local time
 * stepping runs every kernel on one cluster's cells and facets through these lists. */
#define CELL(cells, j) ((cells) ? (cells)[j] : (int64_t)(j))

/* Dt[r][j][i] = D_r[i][j] = int phi_i d(phi_j)/dX_r. add = 0 writes b (no zeroing pass). */
void bulk_volume(int nc, const int64_t *cells, int nb_, const double *y, double *b,
                 const int64_t *dofs, const double *Dt, const double *detJ, const double *Jinv,
                 int add)
{
    double u[5][NB], d[2][5][NB], r[5][NB];
    for (int j0 = 0; j0 < nc; ++j0)
    {
        const int64_t c = CELL(cells, j0);
        load_cell(y, dofs, c, u);
        memset(d, 0, sizeof(d));
        for (int rr = 0; rr < 2; ++rr)
            for (int j = 0; j < NB; ++j)
            {
                const double *col = Dt + ((int64_t)rr * NB + j) * NB;
                for (int k = 0; k < 5; ++k)
                {
                    const double ukj = u[k][j];
                    for (int i = 0; i < NB; ++i)
                        d[rr][k][i] += col[i] * ukj;
                }
            }
        const double *Ji = Jinv + 4 * (int64_t)c; /* Ji[r*2 + i] = dX_r/dx_i */
        const double dJ = detJ[c];
        const double wx0 = dJ * Ji[0], wx1 = dJ * Ji[2]; /* d/dx = sum_r Jinv[r,0] d/dX_r */
        const double wy0 = dJ * Ji[1], wy1 = dJ * Ji[3];
        for (int i = 0; i < NB; ++i)
        {
            /* k: 0 vx, 1 vy, 2 sxx, 3 sxy, 4 syy */
            const double sxx_x = wx0 * d[0][2][i] + wx1 * d[1][2][i];
            const double sxy_x = wx0 * d[0][3][i] + wx1 * d[1][3][i];
            const double sxy_y = wy0 * d[0][3][i] + wy1 * d[1][3][i];
            const double syy_y = wy0 * d[0][4][i] + wy1 * d[1][4][i];
            const double vx_x = wx0 * d[0][0][i] + wx1 * d[1][0][i];
            const double vx_y = wy0 * d[0][0][i] + wy1 * d[1][0][i];
            const double vy_x = wx0 * d[0][1][i] + wx1 * d[1][1][i];
            const double vy_y = wy0 * d[0][1][i] + wy1 * d[1][1][i];
            r[0][i] = sxx_x + sxy_y;
            r[1][i] = sxy_x + syy_y;
            r[2][i] = vx_x;
            r[3][i] = vx_y + vy_x;
            r[4][i] = vy_y;
        }
        put_cell(b, dofs, c, r, add);
    }
}

/* bonded Riemann solution of one component, MODEL.md (3a)-(3b), with the facet's impedance
 * factors k = [Zm/Zs, Zp/Zs, Zp Zm/Zs, 1/Zs] precomputed (Zs = Zp + Zm) */
static inline void bonded1(double sp, double sm, double vp, double vm, const double *k,
                           double *s, double *v)
{
    *s = k[0] * sp + k[1] * sm + k[2] * (vm - vp);
    *v = k[3] * (sm - sp) + k[1] * vp + k[0] * vm;
}

/* Facet traces use only the NF = p + 1 basis functions of the facet's nodes (the others
 * vanish on it): fn[f][m] is the m-th of them, Tf[f][o][q][m] its value at point q. */
#define NF (NQ)

static inline void load_facet(const double *y, const int64_t *dofs, int64_t c, const int64_t *fn,
                              double out[5][NF])
{
    for (int m = 0; m < NF; ++m)
    {
        const int i = (int)fn[m];
        out[0][m] = y[DOF(dofs, c, 2 * i)];
        out[1][m] = y[DOF(dofs, c, 2 * i + 1)];
        out[2][m] = y[DOF(dofs, c, 2 * NB + 3 * i)];
        out[3][m] = y[DOF(dofs, c, 2 * NB + 3 * i + 1)];
        out[4][m] = y[DOF(dofs, c, 2 * NB + 3 * i + 2)];
    }
}

static inline void add_facet(double *b, const int64_t *dofs, int64_t c, const int64_t *fn,
                             double r[5][NF])
{
    for (int m = 0; m < NF; ++m)
    {
        const int i = (int)fn[m];
        b[DOF(dofs, c, 2 * i)] += r[0][m];
        b[DOF(dofs, c, 2 * i + 1)] += r[1][m];
        b[DOF(dofs, c, 2 * NB + 3 * i)] += r[2][m];
        b[DOF(dofs, c, 2 * NB + 3 * i + 1)] += r[3][m];
        b[DOF(dofs, c, 2 * NB + 3 * i + 2)] += r[4][m];
    }
}

/* Facet modes (local time stepping): bit s (s = 0, 1) adds side s's whole facet term to b; bit
 * 2 + s adds only its numerical-flux part (the Riemann traction and velocity, without the
 * side's own trace) times wf to bf, negated when bit 4 is set: the flux register. sel == NULL:
 * all nf facets; mode == NULL: every facet whole on both sides (the global operator). */
enum { FULL0 = 1, FULL1 = 2, FLUX0 = 4, FLUX1 = 8, FLUX_NEG = 16 };

/* g (5 x NQ) -> r (5 x NF): the facet-node residual of one side */
static inline void facet_residual(const double *T, double g[5][NQ], double r[5][NF])
{
    memset(r, 0, sizeof(double) * 5 * NF);
    for (int q = 0; q < NQ; ++q)
        for (int k = 0; k < 5; ++k)
        {
            const double gk = g[k][q];
            for (int m = 0; m < NF; ++m)
                r[k][m] += T[q * NF + m] * gk;
        }
}

void bulk_facets(int nf, const int64_t *sel, const int32_t *mode, double wf, int nc_owned,
                 int nb_, int nq_, const double *y, double *b, double *bf, const int64_t *dofs,
                 const double *Tf, const int64_t *fnodes, const double *qw, const int64_t *fc,
                 const int64_t *flf, const int64_t *fo, const double *normal,
                 const double *length, const double *zk)
{
    double u[5][NF], r[5][NF];
    double tr[2][4][NQ]; /* per side: vx, vy, tx, ty at the points */
    double g[5][NQ];
    for (int i0 = 0; i0 < nf; ++i0)
    {
        const int64_t f = CELL(sel, i0);
        const int m_f = mode ? mode[i0] : (FULL0 | FULL1);
        const double nx = normal[2 * f], ny = normal[2 * f + 1];
        const double *Ts[2];
        const int64_t *fns[2];
        for (int side = 0; side < 2; ++side)
        {
            const int64_t c = fc[2 * f + side];
            const int64_t lf = flf[2 * f + side];
            fns[side] = fnodes + lf * NF;
            load_facet(y, dofs, c, fns[side], u);
            const double *T = Tf + ((lf * 2 + fo[2 * f + side]) * NQ) * NF;
            Ts[side] = T;
            double a[5][NQ];
            for (int q = 0; q < NQ; ++q)
                for (int k = 0; k < 5; ++k)
                {
                    double acc = 0.0;
                    for (int m = 0; m < NF; ++m)
                        acc += T[q * NF + m] * u[k][m];
                    a[k][q] = acc;
                }
            for (int q = 0; q < NQ; ++q)
            {
                tr[side][0][q] = a[0][q];
                tr[side][1][q] = a[1][q];
                tr[side][2][q] = a[2][q] * nx + a[3][q] * ny;
                tr[side][3][q] = a[3][q] * nx + a[4][q] * ny;
            }
        }
        double Fs[2][NQ], Fv[2][NQ];
        const double *kn = zk + 8 * (int64_t)f, *kt = kn + 4;
        for (int q = 0; q < NQ; ++q)
        {
            /* normal (n) and tangential (t = (-ny, nx)) parts */
            double s_n, v_n, s_t, v_t;
            bonded1(tr[0][2][q] * nx + tr[0][3][q] * ny, tr[1][2][q] * nx + tr[1][3][q] * ny,
                    tr[0][0][q] * nx + tr[0][1][q] * ny, tr[1][0][q] * nx + tr[1][1][q] * ny,
                    kn, &s_n, &v_n);
            bonded1(-tr[0][2][q] * ny + tr[0][3][q] * nx, -tr[1][2][q] * ny + tr[1][3][q] * nx,
                    -tr[0][0][q] * ny + tr[0][1][q] * nx, -tr[1][0][q] * ny + tr[1][1][q] * nx,
                    kt, &s_t, &v_t);
            Fs[0][q] = s_n * nx - s_t * ny;
            Fs[1][q] = s_n * ny + s_t * nx;
            Fv[0][q] = v_n * nx - v_t * ny;
            Fv[1][q] = v_n * ny + v_t * nx;
        }
        for (int side = 0; side < 2; ++side)
        {
            const int64_t c = fc[2 * f + side];
            if (c >= nc_owned)
                continue;
            const double sg = side == 0 ? 1.0 : -1.0;
            const double mx = sg * nx, my = sg * ny;
            if (m_f & (FULL0 << side))
            {
                for (int q = 0; q < NQ; ++q)
                {
                    const double w = qw[q] * length[f];
                    const double dt0 = sg * (Fs[0][q] - tr[side][2][q]) * w;
                    const double dt1 = sg * (Fs[1][q] - tr[side][3][q]) * w;
                    const double dv0 = (Fv[0][q] - tr[side][0][q]) * w;
                    const double dv1 = (Fv[1][q] - tr[side][1][q]) * w;
                    g[0][q] = dt0;
                    g[1][q] = dt1;
                    g[2][q] = mx * dv0;
                    g[3][q] = my * dv0 + mx * dv1;
                    g[4][q] = my * dv1;
                }
                facet_residual(Ts[side], g, r);
                add_facet(b, dofs, c, fns[side], r);
            }
            if (m_f & (FLUX0 << side))
            {
                const double s = (m_f & FLUX_NEG) ? -wf : wf;
                for (int q = 0; q < NQ; ++q)
                {
                    const double w = qw[q] * length[f] * s;
                    const double dv0 = Fv[0][q] * w, dv1 = Fv[1][q] * w;
                    g[0][q] = sg * Fs[0][q] * w;
                    g[1][q] = sg * Fs[1][q] * w;
                    g[2][q] = mx * dv0;
                    g[3][q] = my * dv0 + mx * dv1;
                    g[4][q] = my * dv1;
                }
                facet_residual(Ts[side], g, r);
                add_facet(bf, dofs, c, fns[side], r);
            }
        }
    }
}

/* Block-diagonal mass on affine cells: M_c = detJ_c (M_ref (x) W_c), W_c = rho_c I_2 on v and
 * the 3x3 compliance weight on sigma. out = M^-1 b on owned cells (Minv symmetric). */
void mass_solve(int nc, const int64_t *cells, int nb_, const double *b, double *out,
                const int64_t *dofs, const double *Minv, const double *inv_rho_detJ,
                const double *Winv)
{
    double u[5][NB], a[5][NB], r[5][NB];
    for (int j0 = 0; j0 < nc; ++j0)
    {
        const int64_t c = CELL(cells, j0);
        load_cell(b, dofs, c, u);
        memset(a, 0, sizeof(a));
        for (int j = 0; j < NB; ++j)
        {
            const double *Mj = Minv + (int64_t)j * NB;
            for (int k = 0; k < 5; ++k)
            {
                const double ukj = u[k][j];
                for (int i = 0; i < NB; ++i)
                    a[k][i] += Mj[i] * ukj;
            }
        }
        const double sv = inv_rho_detJ[c];
        const double *Wi = Winv + 9 * (int64_t)c; /* already divided by detJ */
        for (int i = 0; i < NB; ++i)
        {
            r[0][i] = sv * a[0][i];
            r[1][i] = sv * a[1][i];
            for (int k = 0; k < 3; ++k)
                r[2 + k][i] = Wi[3 * k] * a[2][i] + Wi[3 * k + 1] * a[3][i] + Wi[3 * k + 2] * a[4][i];
        }
        put_cell(out, dofs, c, r, 0);
    }
}

/* kinetic and strain energy 1/2 y^T M y over owned cells */
void mass_energy(int nc_owned, int nb_, const double *y, const int64_t *dofs, const double *M,
                 const double *rho_detJ, const double *W, double *energies)
{
    double u[5][NB], a[5][NB];
    double kin = 0.0, str = 0.0;
    for (int c = 0; c < nc_owned; ++c)
    {
        load_cell(y, dofs, c, u);
        memset(a, 0, sizeof(a));
        for (int j = 0; j < NB; ++j)
        {
            const double *Mj = M + (int64_t)j * NB;
            for (int k = 0; k < 5; ++k)
            {
                const double ukj = u[k][j];
                for (int i = 0; i < NB; ++i)
                    a[k][i] += Mj[i] * ukj;
            }
        }
        const double *Wc = W + 9 * (int64_t)c; /* already multiplied by detJ */
        double ek = 0.0, es = 0.0;
        for (int i = 0; i < NB; ++i)
        {
            ek += u[0][i] * a[0][i] + u[1][i] * a[1][i];
            for (int k = 0; k < 3; ++k)
                es += u[2 + k][i] * (Wc[3 * k] * a[2][i] + Wc[3 * k + 1] * a[3][i] + Wc[3 * k + 2] * a[4][i]);
        }
        kin += 0.5 * rho_detJ[c] * ek;
        str += 0.5 * es;
    }
    energies[0] = kin;
    energies[1] = str;
}

/* Cell-subset vector operations of local time stepping (contiguous DG layout: cell c owns
 * c*ND .. c*ND + ND - 1). out = x0 + sum_j a[j] x_j over the listed cells, the terms added one
 * after the other as in a sequence of axpys (x_j == NULL: skipped). out may alias x0. */
void cells_lincomb(int nc, const int64_t *cells, double *out, const double *x0, const double *a,
                   const double *x1, const double *x2, const double *x3, const double *x4)
{
    const double *xs[4] = {x1, x2, x3, x4};
    for (int j0 = 0; j0 < nc; ++j0)
    {
        const int64_t o = CELL(cells, j0) * ND;
        double t[ND];
        for (int k = 0; k < ND; ++k)
            t[k] = x0[o + k];
        for (int j = 0; j < 4; ++j)
        {
            if (!xs[j] || a[j] == 0.0)
                continue;
            const double aj = a[j], *x = xs[j] + o;
            for (int k = 0; k < ND; ++k)
                t[k] += aj * x[k];
        }
        for (int k = 0; k < ND; ++k)
            out[o + k] = t[k];
    }
}

/* sum over the listed cells of x . y */
double cells_dot(int nc, const int64_t *cells, const double *x, const double *y)
{
    double acc = 0.0;
    for (int j0 = 0; j0 < nc; ++j0)
    {
        const int64_t o = CELL(cells, j0) * ND;
        for (int k = 0; k < ND; ++k)
            acc += x[o + k] * y[o + k];
    }
    return acc;
}

/* --- local time stepping: one cluster's stage in one call (timestepping/lts_stage.py) ------
 * The arrays of the integrator and the kernels' data (lts_data, set once per mesh) and one
 * cluster's index lists (lts_cluster), contiguous DG layout only. A stage is three phases:
 * the evaluation state on the cluster's cells and halos, the bulk residual of the cluster
 * (into b, and the flux register R), and the power z . b plus K_i = M^-1 b on its cells.
 * DOLFINx-assembled terms and the ghost update go between phases; without them one call does
 * all three (the per-stage Python and cffi overhead is what limits small fine clusters). */
/* lts_data and lts_cluster: _bulk.h */

enum { STAGE_STATE = 1, STAGE_BULK = 2, STAGE_SOLVE = 4 };

/* out = x0 + sum_{j < n} a[j] x[j] on the listed cells (zero terms skipped, added in order) */
static void lincomb_n(int nc, const int64_t *cells, double *out, const double *x0,
                      const double *a, double *const *x, int n)
{
    double aa[4] = {0.0, 0.0, 0.0, 0.0};
    const double *xs[4] = {0, 0, 0, 0};
    for (int j = 0; j < n; ++j)
    {
        aa[j] = a[j];
        xs[j] = x[j];
    }
    cells_lincomb(nc, cells, out, x0, aa, xs[0], xs[1], xs[2], xs[3]);
}

/* Stage i of a cluster. ast: dt A[i][:] (the stage state from y0 and K_0..K_{i-1}); af: the
 * finer halo's predictor y + af K_0 (0: y); ac: the coarser halo's dense output y0 + sum
 * ac[j] K_j (all ns stages); wf: the register weight dt b_i. Returns the local power (phase
 * STAGE_SOLVE), else 0. */
double lts_stage(const lts_data *d, const lts_cluster *c, int i, const double *ast, double af,
                 const double *ac, double wf, int phase)
{
    if (phase & STAGE_STATE)
    {
        lincomb_n(c->nc, c->cells, d->z, d->y0, ast, d->K, i);
        if (c->nhf)
            lincomb_n(c->nhf, c->halo_fine, d->z, d->y, &af, d->K, af != 0.0);
        if (c->nhc)
            lincomb_n(c->nhc, c->halo_coarse, d->z, d->y0, ac, d->K, d->ns);
    }
    if (phase & STAGE_BULK)
    {
        bulk_volume(c->nc, c->cells, NB, d->z, d->b, 0, d->Dt, d->detJ, d->Jinv, 0);
        bulk_facets(c->nf, c->facets, c->modes, wf, d->nc_owned, NB, NQ, d->z, d->b, d->R, 0,
                    d->Tf, d->fnodes, d->qw, d->fc, d->flf, d->fo, d->normal, d->length, d->zk);
    }
    if (!(phase & STAGE_SOLVE))
        return 0.0;
    const double power = cells_dot(c->nc, c->cells, d->z, d->b);
    mass_solve(c->nc, c->cells, NB, d->b, d->K[i], 0, d->Minv, d->inv_rho_detJ, d->Winv);
    return power;
}

/* The reflux of a cluster's rows next to the finer cluster: y += M^-1 R there, R = 0; returns
 * the local energy change (y + Delta/2) . R. */
double lts_reflux(const lts_data *d, const lts_cluster *c)
{
    const int n = c->nrf;
    const int64_t *rows = c->reflux;
    mass_solve(n, rows, NB, d->R, d->tmp, 0, d->Minv, d->inv_rho_detJ, d->Winv);
    const double de = cells_dot(n, rows, d->y, d->R) + 0.5 * cells_dot(n, rows, d->tmp, d->R);
    const double one = 1.0;
    lincomb_n(n, rows, d->y, d->y, &one, &d->tmp, 1);
    for (int j0 = 0; j0 < n; ++j0)
        memset(d->R + CELL(rows, j0) * ND, 0, sizeof(double) * ND);
    return de;
}
