/* Bulk DG right-hand side on affine triangles: volume terms + bonded interior fluxes.
 * A transcription of BulkOperator._apply_numpy (the reference); see bulk.py for the layout.
 * Cell dofs: v (nb x 2) then sigma (nb x 3: xx, xy, yy), node-major. */
#include <stdint.h>
#include <string.h>

#define MAXNB 15
#define MAXNQ 8

static void gather(const double *y, const int64_t *dofs, int nd, double *out)
{
    for (int k = 0; k < nd; ++k)
        out[k] = y[dofs[k]];
}

static void scatter_add(double *b, const int64_t *dofs, int nd, const double *r)
{
    for (int k = 0; k < nd; ++k)
        b[dofs[k]] += r[k];
}

void bulk_volume(int nc_owned, int nb, const double *y, double *b, const int64_t *dofs,
                 const double *D, const double *detJ, const double *Jinv)
{
    const int nd = 5 * nb;
    double yc[5 * MAXNB], r[5 * MAXNB];
    for (int c = 0; c < nc_owned; ++c)
    {
        gather(y, dofs + (int64_t)c * nd, nd, yc);
        const double *v = yc, *s = yc + 2 * nb;
        const double *Ji = Jinv + 4 * (int64_t)c; /* Ji[r*2 + i] = dX_r/dx_i */
        const double dJ = detJ[c];
        for (int i = 0; i < nb; ++i)
        {
            double ds[2][3] = {{0, 0, 0}, {0, 0, 0}}, dv[2][2] = {{0, 0}, {0, 0}};
            for (int rr = 0; rr < 2; ++rr)
            {
                const double *Dr = D + ((int64_t)rr * nb + i) * nb;
                for (int j = 0; j < nb; ++j)
                {
                    const double d = Dr[j];
                    ds[rr][0] += d * s[3 * j];
                    ds[rr][1] += d * s[3 * j + 1];
                    ds[rr][2] += d * s[3 * j + 2];
                    dv[rr][0] += d * v[2 * j];
                    dv[rr][1] += d * v[2 * j + 1];
                }
            }
            const double wx0 = dJ * Ji[0], wx1 = dJ * Ji[2]; /* d/dx = sum_r Jinv[r,0] d/dX_r */
            const double wy0 = dJ * Ji[1], wy1 = dJ * Ji[3];
            double Sx[3], Sy[3], Vx[2], Vy[2];
            for (int k = 0; k < 3; ++k)
            {
                Sx[k] = wx0 * ds[0][k] + wx1 * ds[1][k];
                Sy[k] = wy0 * ds[0][k] + wy1 * ds[1][k];
            }
            for (int k = 0; k < 2; ++k)
            {
                Vx[k] = wx0 * dv[0][k] + wx1 * dv[1][k];
                Vy[k] = wy0 * dv[0][k] + wy1 * dv[1][k];
            }
            r[2 * i] = Sx[0] + Sy[1];
            r[2 * i + 1] = Sx[1] + Sy[2];
            r[2 * nb + 3 * i] = Vx[0];
            r[2 * nb + 3 * i + 1] = Vy[0] + Vx[1];
            r[2 * nb + 3 * i + 2] = Vy[1];
        }
        scatter_add(b, dofs + (int64_t)c * nd, nd, r);
    }
}

/* bonded Riemann solution of one component, MODEL.md (3a)-(3b) */
static inline void bonded1(double sp, double sm, double vp, double vm, double Zp, double Zm,
                           double *s, double *v)
{
    const double Zs = Zp + Zm;
    *s = (Zm * sp + Zp * sm) / Zs + Zp * Zm * (vm - vp) / Zs;
    *v = (sm - sp) / Zs + (Zp * vp + Zm * vm) / Zs;
}

void bulk_facets(int nf, int nc_owned, int nb, int nq, const double *y, double *b,
                 const int64_t *dofs, const double *T, const double *qw, const int64_t *fc,
                 const int64_t *flf, const int64_t *fo, const double *normal,
                 const double *length, const double *Z1, const double *Z2)
{
    const int nd = 5 * nb;
    double yc[2][5 * MAXNB], r[5 * MAXNB];
    double tr[2][MAXNQ][2], vq[2][MAXNQ][2], Fs[MAXNQ][2], Fv[MAXNQ][2];
    for (int f = 0; f < nf; ++f)
    {
        const double nx = normal[2 * f], ny = normal[2 * f + 1];
        const double *Tside[2];
        for (int side = 0; side < 2; ++side)
        {
            const int64_t c = fc[2 * f + side];
            gather(y, dofs + c * nd, nd, yc[side]);
            const double *Ts = T + ((flf[2 * f + side] * 2 + fo[2 * f + side]) * nq) * nb;
            Tside[side] = Ts;
            const double *v = yc[side], *s = yc[side] + 2 * nb;
            for (int q = 0; q < nq; ++q)
            {
                double a0 = 0, a1 = 0, sxx = 0, sxy = 0, syy = 0;
                for (int i = 0; i < nb; ++i)
                {
                    const double t = Ts[q * nb + i];
                    a0 += t * v[2 * i];
                    a1 += t * v[2 * i + 1];
                    sxx += t * s[3 * i];
                    sxy += t * s[3 * i + 1];
                    syy += t * s[3 * i + 2];
                }
                vq[side][q][0] = a0;
                vq[side][q][1] = a1;
                tr[side][q][0] = sxx * nx + sxy * ny;
                tr[side][q][1] = sxy * nx + syy * ny;
            }
        }
        const int64_t c0 = fc[2 * f], c1 = fc[2 * f + 1];
        for (int q = 0; q < nq; ++q)
        {
            /* normal (n) and tangential (t = (-ny, nx)) parts */
            double s_n, v_n, s_t, v_t;
            bonded1(tr[0][q][0] * nx + tr[0][q][1] * ny, tr[1][q][0] * nx + tr[1][q][1] * ny,
                    vq[0][q][0] * nx + vq[0][q][1] * ny, vq[1][q][0] * nx + vq[1][q][1] * ny,
                    Z1[c0], Z1[c1], &s_n, &v_n);
            bonded1(-tr[0][q][0] * ny + tr[0][q][1] * nx, -tr[1][q][0] * ny + tr[1][q][1] * nx,
                    -vq[0][q][0] * ny + vq[0][q][1] * nx, -vq[1][q][0] * ny + vq[1][q][1] * nx,
                    Z2[c0], Z2[c1], &s_t, &v_t);
            Fs[q][0] = s_n * nx - s_t * ny;
            Fs[q][1] = s_n * ny + s_t * nx;
            Fv[q][0] = v_n * nx - v_t * ny;
            Fv[q][1] = v_n * ny + v_t * nx;
        }
        for (int side = 0; side < 2; ++side)
        {
            const int64_t c = fc[2 * f + side];
            if (c >= nc_owned)
                continue;
            const double sg = side == 0 ? 1.0 : -1.0;
            const double mx = sg * nx, my = sg * ny;
            const double *Ts = Tside[side];
            memset(r, 0, sizeof(double) * nd);
            for (int q = 0; q < nq; ++q)
            {
                const double w = qw[q] * length[f];
                const double dt0 = sg * (Fs[q][0] - tr[side][q][0]) * w;
                const double dt1 = sg * (Fs[q][1] - tr[side][q][1]) * w;
                const double dv0 = (Fv[q][0] - vq[side][q][0]) * w;
                const double dv1 = (Fv[q][1] - vq[side][q][1]) * w;
                const double gxx = mx * dv0, gxy = my * dv0 + mx * dv1, gyy = my * dv1;
                for (int i = 0; i < nb; ++i)
                {
                    const double t = Ts[q * nb + i];
                    r[2 * i] += t * dt0;
                    r[2 * i + 1] += t * dt1;
                    r[2 * nb + 3 * i] += t * gxx;
                    r[2 * nb + 3 * i + 1] += t * gxy;
                    r[2 * nb + 3 * i + 2] += t * gyy;
                }
            }
            scatter_add(b, dofs + c * nd, nd, r);
        }
    }
}

/* Block-diagonal mass on affine cells: M_c = detJ_c (M_ref (x) W_c), W_c = rho_c I_2 on v and
 * the 3x3 compliance weight on sigma. out = M^-1 b on owned cells. */
void mass_solve(int nc_owned, int nb, const double *b, double *out, const int64_t *dofs,
                const double *Minv, const double *inv_rho_detJ, const double *Winv)
{
    const int nd = 5 * nb;
    double bc[5 * MAXNB], r[5 * MAXNB];
    for (int c = 0; c < nc_owned; ++c)
    {
        const int64_t *dc = dofs + (int64_t)c * nd;
        gather(b, dc, nd, bc);
        const double sv = inv_rho_detJ[c];
        const double *Wi = Winv + 9 * (int64_t)c; /* already divided by detJ */
        for (int i = 0; i < nb; ++i)
        {
            double a[5] = {0, 0, 0, 0, 0};
            const double *Mi = Minv + (int64_t)i * nb;
            for (int j = 0; j < nb; ++j)
            {
                const double m = Mi[j];
                a[0] += m * bc[2 * j];
                a[1] += m * bc[2 * j + 1];
                a[2] += m * bc[2 * nb + 3 * j];
                a[3] += m * bc[2 * nb + 3 * j + 1];
                a[4] += m * bc[2 * nb + 3 * j + 2];
            }
            r[2 * i] = sv * a[0];
            r[2 * i + 1] = sv * a[1];
            for (int k = 0; k < 3; ++k)
                r[2 * nb + 3 * i + k] = Wi[3 * k] * a[2] + Wi[3 * k + 1] * a[3] + Wi[3 * k + 2] * a[4];
        }
        for (int k = 0; k < nd; ++k)
            out[dc[k]] = r[k];
    }
}

/* kinetic and strain energy 1/2 y^T M y over owned cells */
void mass_energy(int nc_owned, int nb, const double *y, const int64_t *dofs, const double *M,
                 const double *rho_detJ, const double *W, double *energies)
{
    const int nd = 5 * nb;
    double yc[5 * MAXNB];
    double kin = 0.0, str = 0.0;
    for (int c = 0; c < nc_owned; ++c)
    {
        gather(y, dofs + (int64_t)c * nd, nd, yc);
        const double *Wc = W + 9 * (int64_t)c; /* already multiplied by detJ */
        double ek = 0.0, es = 0.0;
        for (int i = 0; i < nb; ++i)
        {
            double a[5] = {0, 0, 0, 0, 0};
            const double *Mi = M + (int64_t)i * nb;
            for (int j = 0; j < nb; ++j)
            {
                const double m = Mi[j];
                a[0] += m * yc[2 * j];
                a[1] += m * yc[2 * j + 1];
                a[2] += m * yc[2 * nb + 3 * j];
                a[3] += m * yc[2 * nb + 3 * j + 1];
                a[4] += m * yc[2 * nb + 3 * j + 2];
            }
            ek += yc[2 * i] * a[0] + yc[2 * i + 1] * a[1];
            for (int k = 0; k < 3; ++k)
                es += yc[2 * nb + 3 * i + k] * (Wc[3 * k] * a[2] + Wc[3 * k + 1] * a[3] + Wc[3 * k + 2] * a[4]);
        }
        kin += 0.5 * rho_detJ[c] * ek;
        str += 0.5 * es;
    }
    energies[0] = kin;
    energies[1] = str;
}
