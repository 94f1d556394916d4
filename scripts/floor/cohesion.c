/* The objective cohesion pass by mirror units of cdem.kernels.cohesion
 * (cohesive_forces_units, one part) written in C, for scripts/bench_floor.py: the same
 * unit rows, the same arithmetic, the same branch-free weighting of a unit's two
 * interactions, one scatter per unit. Breakage is detected and counted but not
 * recorded (the benchmark state breaks nothing). */
#include <math.h>
#include <stdint.h>
#include <string.h>

enum {AIX, AIY, AJX, AJY, N0X, N0Y, L0, KN, KT, CN, CT, DN_MAX, DT_MAX, CB0, SB0};
#define NBF 15  /* cdem.kernels.cohesion.N_BOND_FIELDS */
#define NPK 8   /* bpk columns: x, y, cos and sin of half the angle, vx, vy, w */

int64_t cohesion_units(const double *bpk, const int64_t *bb, const double *bp,
                       const int64_t *units, int64_t n_units, const int64_t *b_state,
                       double *acc, int64_t n_bodies, double damping_scale) {
    memset(acc, 0, sizeof(double) * 3 * n_bodies);
    int64_t broke = 0;
    for (int64_t q = 0; q < n_units; q++) {
        int64_t k = units[2 * q];
        int64_t i = bb[2 * k], j = bb[2 * k + 1];
        const double *r = bp + q * NBF, *bi = bpk + NPK * i, *bj = bpk + NPK * j;
        double chi = bi[2], shi = bi[3], chj = bj[2], shj = bj[3];
        double ci = chi * chi - shi * shi, si = 2.0 * shi * chi;
        double cj = chj * chj - shj * shj, sj = 2.0 * shj * chj;
        double aix = ci * r[AIX] - si * r[AIY], aiy = si * r[AIX] + ci * r[AIY];
        double ajx = cj * r[AJX] - sj * r[AJY], ajy = sj * r[AJX] + cj * r[AJY];
        double cs = chi * chj - shi * shj, ss = shi * chj + chi * shj;
        double cp = cs * r[CB0] + ss * r[SB0], sp = ss * r[CB0] - cs * r[SB0];
        double nx = cp * r[N0X] - sp * r[N0Y], ny = sp * r[N0X] + cp * r[N0Y];
        double tx = -ny, ty = nx;
        double ddx = bj[0] - bi[0], ddy = bj[1] - bi[1], ex = ajx - aix, ey = ajy - aiy;
        double wi = bi[6], wj = bj[6], spin = 0.5 * (wi + wj);
        double vx = (bj[4] - bi[4]) + spin * ddy, vy = (bj[5] - bi[5]) - spin * ddx;
        double wx = (wi * aiy - wj * ajy) + spin * ey, wy = (wj * ajx - wi * aix) - spin * ex;
        double l0 = r[L0], bx = ddx - l0 * nx, by = ddy - l0 * ny;
        double dn0 = bx * nx + by * ny, dn1 = ex * nx + ey * ny;
        double dt0 = bx * tx + by * ty, dt1 = ex * tx + ey * ty;
        double un0 = vx * nx + vy * ny, un1 = wx * nx + wy * ny;
        double ut0 = vx * tx + vy * ty, ut1 = wx * tx + wy * ty;
        double kn = r[KN], kt = r[KT], cn = damping_scale * r[CN], ct = damping_scale * r[CT];
        double fx = 0.0, fy = 0.0, tqi = 0.0, tqj = 0.0;
        for (int m = 0; m < 2; m++) {
            double sg = m == 0 ? 1.0 : -1.0;
            double dn = dn0 + sg * dn1, dt = dt0 + sg * dt1;
            double fn = -(kn * dn + cn * (un0 + sg * un1));
            double ft = -(kt * dt + ct * (ut0 + sg * ut1));
            double gx = fn * nx - ft * ny, gy = fn * ny + ft * nx;
            double dx = ddx + sg * ex, dy = ddy + sg * ey;
            double extra = -0.5 * (dx * gy - dy * gx);
            int on = (m == 0 || units[2 * q + 1] == 2) && b_state[k + m] == 0;
            int brk = on && (dn > r[DN_MAX] || fabs(dt) > r[DT_MAX]);
            double w = (on && !brk) ? 1.0 : 0.0;
            broke += brk;
            fx += w * gx;
            fy += w * gy;
            tqj += w * (sg * (ajx * gy - ajy * gx) + extra);
            tqi += w * (-sg * (aix * gy - aiy * gx) + extra);
        }
        acc[3 * i] -= fx;
        acc[3 * i + 1] -= fy;
        acc[3 * i + 2] += tqi;
        acc[3 * j] += fx;
        acc[3 * j + 1] += fy;
        acc[3 * j + 2] += tqj;
    }
    return broke;
}
