/* The Gauss-Seidel sweep of cdem.kernels.contact (gauss_seidel, one thread, no
 * relaxation) written in C, for scripts/bench_floor.py: the same rows, the same block
 * order, the same local solve, so that gcc -O3 -march=native shows what this machine
 * gives for the algorithm without Numba.
 *
 * Lower-bound variants (not solvers; they only time parts of the work):
 *   -DSTICK_ONLY    the local solve replaced by its sticking case (no branches);
 *   -DNO_WRITEBACK  the impulse not added to the body velocities (no dependency from
 *                   one row to the next through the velocities).
 */
#include <math.h>
#include <stdint.h>

enum {NX, NY, RIN, RIT, RJN, RJT, WNN, WNT, MU, TARGET, RN, RT, IWNN, I11, I12, I22, WTT,
      ISP, ISM};
#define NF 24        /* cdem.kernels.contact.N_CONTACT_FIELDS */
#define GS_BLOCK 16  /* cdem.kernels.contact.GS_BLOCK */

static inline void local_solve(const double *c, double an, double at, double *prn,
                               double *prt) {
    double rn0 = c[RN], rt0 = c[RT], wnt = c[WNT];
#ifdef STICK_ONLY
    double i12 = c[I12];
    *prn = rn0 - (c[I11] * an + i12 * at);
    *prt = rt0 - (i12 * an + c[I22] * at);
    (void)wnt;
#else
    double qn = an - c[WNN] * rn0 - wnt * rt0;
    if (qn >= 0.0) { *prn = 0.0; *prt = 0.0; return; }
    double mu = c[MU];
    if (mu == 0.0) { *prn = -qn * c[IWNN]; *prt = 0.0; return; }
    double i12 = c[I12];
    double rn = rn0 - (c[I11] * an + i12 * at);
    double rt = rt0 - (i12 * an + c[I22] * at);
    if (rn > 0.0 && fabs(rt) <= mu * rn) { *prn = rn; *prt = rt; return; }
    double wtt = c[WTT];
    double qt = at - wnt * rn0 - wtt * rt0;
    double s = rt > 0.0 ? 1.0 : -1.0;
    for (int pass = 0; pass < 2; pass++) {
        rn = -qn * (s > 0.0 ? c[ISP] : c[ISM]);
        double ut = (wnt + s * mu * wtt) * rn + qt;
        if (rn > 0.0 && s * ut <= 0.0) { *prn = rn; *prt = s * mu * rn; return; }
        s = -s;
    }
    *prn = -qn * c[IWNN];
    *prt = 0.0;
#endif
}

static double sweep(double *cf, const int64_t *cb, const int64_t *block_start, int64_t b_lo,
                    int64_t b_hi, int64_t row_end, double *vel, const double *invm) {
    double sum = 0.0;
    for (int64_t b = b_lo; b < b_hi; b++) {
        int64_t first = block_start[b];
        int64_t end = first + GS_BLOCK < row_end ? first + GS_BLOCK : row_end;
        for (int64_t k = first; k < end; k++) {
            double *c = cf + k * NF;
            int64_t i = cb[2 * k], j = cb[2 * k + 1];
            double *vi = vel + 3 * i, *vj = vel + 3 * j;
            const double *mi = invm + 3 * i, *mj = invm + 3 * j;
            double nx = c[NX], ny = c[NY], rin = c[RIN], rit = c[RIT], rjn = c[RJN],
                   rjt = c[RJT];
            double rn0 = c[RN], rt0 = c[RT];
            double dvx = vj[0] - vi[0], dvy = vj[1] - vi[1];
            double un = nx * dvx + ny * dvy + vj[2] * rjn - vi[2] * rin;
            double ut = -ny * dvx + nx * dvy + vj[2] * rjt - vi[2] * rit;
            double rn, rt;
            local_solve(c, un - c[TARGET], ut, &rn, &rt);
            double drn = rn - rn0, drt = rt - rt0;
            double px = drn * nx - drt * ny, py = drn * ny + drt * nx;
#ifdef NO_WRITEBACK
            sum += mj[0] * px + mj[1] * py + mj[2] * (drn * rjn + drt * rjt)
                   + mi[0] * px + mi[1] * py + mi[2] * (drn * rin + drt * rit);
#else
            vj[0] += mj[0] * px;
            vj[1] += mj[1] * py;
            vj[2] += mj[2] * (drn * rjn + drt * rjt);
            vi[0] -= mi[0] * px;
            vi[1] -= mi[1] * py;
            vi[2] -= mi[2] * (drn * rin + drt * rit);
#endif
            c[RN] = rn;
            c[RT] = rt;
            sum += drn * drn + drt * drt;
        }
    }
    return sum;
}

/* `sweeps` sweeps over the three row groups (groups = r1, r2, nb1, nb2, nb3 as in
 * cdem.kernels.contact.gauss_seidel), no convergence test. Returns a checksum. */
double gauss_seidel(double *cf, const int64_t *cb, int64_t nc, const int64_t *block_start,
                    const int64_t *groups, double *vel, const double *invm, int64_t sweeps) {
    int64_t r1 = groups[0], r2 = groups[1], nb1 = groups[2], nb12 = nb1 + groups[3],
            nb123 = nb12 + groups[4];
    double sum = 0.0;
    for (int64_t it = 0; it < sweeps; it++) {
        sum += sweep(cf, cb, block_start, 0, nb1, r1, vel, invm);
        sum += sweep(cf, cb, block_start, nb1, nb12, r2, vel, invm);
        sum += sweep(cf, cb, block_start, nb12, nb123, nc, vel, invm);
    }
    return sum;
}
