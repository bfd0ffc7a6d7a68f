/* handwritten_controller.c: the baseline of `pvtol-sym bench`, a careful hand-written C implementation of
 * the same law as the generated pvtol_controller, with the same guards and the same return codes.
 *
 * [u'', tau] = E^-1 (m v - F), v = q_d'''' - K (xi - xi_d), the corrected eq (87): sin and cos once, the
 * shared products once, divisions only where the formula has them. Compiled as its own translation unit,
 * like the library, and called through the same function-pointer loop.
 */
#include "pvtol_controller.h"

#include <math.h>
#ifdef PVTOL_FLOAT
#include <tgmath.h>
#endif

int hw_controller(const pvtol_params *p, const pvtol_real s[8], const pvtol_real r[10], pvtol_real out[2]);

static int hw_finite(const pvtol_real *v, int n) {
  int ok = 1;
  int i;
  for (i = 0; i < n; ++i) ok &= isfinite(v[i]) != 0;
  return ok;
}

int hw_controller(const pvtol_params *p, const pvtol_real s[8], const pvtol_real r[10], pvtol_real out[2]) {
  pvtol_real m, J, g, th, dth, u, du, sn, cs, udth, ex[4], ez[4], vx, vz, f1, f2, a1, a2, ddu, tau;
  if (!p || !s || !r || !out) return PVTOL_ERR_PARAM;
  if (!(isfinite(p->m) && p->m > 0) || !(isfinite(p->J) && p->J > 0) || !(isfinite(p->g) && p->g > 0)) {
    return PVTOL_ERR_PARAM;
  }
  if (p->u_eps < 0) return PVTOL_ERR_PARAM;
  if (!hw_finite(p->k_tra, 4) || !hw_finite(p->k_alt, 4) || !isfinite(p->u_eps)) return PVTOL_ERR_NONFINITE;
  if (!hw_finite(s, 8) || !hw_finite(r, 10)) return PVTOL_ERR_NONFINITE;
  if (fabs(s[6]) <= p->u_eps) return PVTOL_ERR_SINGULAR;

  m = p->m;
  J = p->J;
  g = p->g;
  th = s[4];
  dth = s[5];
  u = s[6];
  du = s[7];
  sn = sin(th);
  cs = cos(th);
  udth = u * dth;
  /* Errors of the flat state (eq 23 order, true derivatives) against the reference. */
  ex[0] = s[0] - r[0];
  ez[0] = s[2] - r[1];
  ex[1] = s[1] - r[2];
  ez[1] = s[3] - r[3];
  ex[2] = -u * sn / m - r[4];
  ez[2] = u * cs / m - g - r[5];
  ex[3] = (-du * sn - udth * cs) / m - r[6];
  ez[3] = (du * cs - udth * sn) / m - r[7];
  vx = r[8] - (p->k_tra[0] * ex[0] + p->k_tra[1] * ex[1] + p->k_tra[2] * ex[2] + p->k_tra[3] * ex[3]);
  vz = r[9] - (p->k_alt[0] * ez[0] + p->k_alt[1] * ez[1] + p->k_alt[2] * ez[2] + p->k_alt[3] * ez[3]);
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
