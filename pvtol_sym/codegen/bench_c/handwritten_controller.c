/* handwritten_controller.c: the baseline of `pvtol-sym bench`, the fastest careful hand-written C version of
 * the law of the generated pvtol_controller that we could write, with the same guarantees and return codes.
 *
 * [u'', tau] = E^-1 (m v - F), v = q_d'''' - K (xi - xi_d), the corrected eq (87): sin and cos once, the
 * shared products once, one reciprocal 1/m instead of four divisions by m, one division by u.
 *
 * Guards: every input is checked, the output is written only on success, an overflow is reported, and the
 * checks run in the documented order (PARAM, then NONFINITE, then SINGULAR, then overflow). They cost the
 * parameter checks, one test of the thrust and one of the result: NaN and infinity propagate through
 * +, -, *, sin and cos and every input reaches u'' without passing through a divisor, so a
 * non-finite input makes u'' non-finite, and the test of the result reports it and an overflow alike. Only
 * the singular path (|u| <= u_eps, which a NaN u or u_eps also takes) scans the inputs, to decide between
 * NONFINITE and SINGULAR. Compiled as its own translation unit, like the library, and called through the
 * same function-pointer loop.
 */
#include "pvtol_controller.h"

#include <math.h>

#ifdef PVTOL_FLOAT
#define HW_SIN sinf
#define HW_COS cosf
#define HW_FABS fabsf
#else
#define HW_SIN sin
#define HW_COS cos
#define HW_FABS fabs
#endif

int hw_controller(const pvtol_params *p, const pvtol_real s[8], const pvtol_real r[10], pvtol_real out[2]);

/* Off the success path: NONFINITE if any input is not finite, else SINGULAR. */
static int hw_singular_or_nonfinite(const pvtol_params *p, const pvtol_real s[8], const pvtol_real r[10]) {
  int i;
  for (i = 0; i < 4; ++i) {
    if (!isfinite(p->k_tra[i]) || !isfinite(p->k_alt[i])) return PVTOL_ERR_NONFINITE;
  }
  for (i = 0; i < 8; ++i) {
    if (!isfinite(s[i])) return PVTOL_ERR_NONFINITE;
  }
  for (i = 0; i < 10; ++i) {
    if (!isfinite(r[i])) return PVTOL_ERR_NONFINITE;
  }
  return isfinite(p->u_eps) ? PVTOL_ERR_SINGULAR : PVTOL_ERR_NONFINITE;
}

int hw_controller(const pvtol_params *p, const pvtol_real s[8], const pvtol_real r[10], pvtol_real out[2]) {
  pvtol_real m, J, g, im, th, dth, u, du, sn, cs, udth, ex2, ez2, ex3, ez3, vx, vz, f1, f2, a1, a2, ddu, tau;
  if (!p || !s || !r || !out) return PVTOL_ERR_PARAM;
  m = p->m;
  J = p->J;
  g = p->g;
  /* Positive normal numbers: 1/m must not overflow. */
  if (!(isnormal(m) && m > 0) || !(isnormal(J) && J > 0) || !(isnormal(g) && g > 0) || p->u_eps < 0) {
    return PVTOL_ERR_PARAM;
  }
  u = s[6];
  if (!(HW_FABS(u) > p->u_eps)) return hw_singular_or_nonfinite(p, s, r);

  th = s[4];
  dth = s[5];
  du = s[7];
  sn = HW_SIN(th);
  cs = HW_COS(th);
  udth = u * dth;
  im = 1 / m; /* one division instead of four */
  /* Errors of x'', z'', x''', z''' (eq 23 order, true derivatives) against the reference. */
  ex2 = -u * sn * im - r[4];
  ez2 = u * cs * im - g - r[5];
  ex3 = (-du * sn - udth * cs) * im - r[6];
  ez3 = (du * cs - udth * sn) * im - r[7];
  vx = r[8] - (p->k_tra[0] * (s[0] - r[0]) + p->k_tra[1] * (s[1] - r[2]) + p->k_tra[2] * ex2 + p->k_tra[3] * ex3);
  vz = r[9] - (p->k_alt[0] * (s[2] - r[1]) + p->k_alt[1] * (s[3] - r[3]) + p->k_alt[2] * ez2 + p->k_alt[3] * ez3);
  f1 = -2 * du * dth * cs + udth * dth * sn;
  f2 = -2 * du * dth * sn - udth * dth * cs;
  a1 = m * vx - f1;
  a2 = m * vz - f2;
  ddu = -sn * a1 + cs * a2;
  tau = J * (-cs * a1 - sn * a2) / u;
  if (!isfinite(ddu) || !isfinite(tau)) return PVTOL_ERR_NONFINITE;
  out[0] = ddu;
  out[1] = tau;
  return PVTOL_OK;
}
