/* closed_loop.c: the paper's Section 4 scenario, in C only, on the generated library.
 *
 * The vehicle starts at rest at the origin, level, with the hover thrust u = m g; the set-point is
 * x_d = -1 m, z_d = 1.5 m (all reference derivatives zero). The closed loop
 *     s' = pvtol_dynamics(s, pvtol_controller(s, ref))
 * is integrated with the classical fixed-step Runge-Kutta method (the controller is evaluated at every
 * stage, as in a continuous-time loop), and the final state is printed, one "name value" per line.
 *
 * usage: closed_loop [dt [t_final]]     (defaults: dt = 1e-3 s, t_final = 25 s)
 * exit status: 0, 2 on bad arguments, 3 if the library returned an error (e.g. the thrust reached u_eps).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "pvtol_controller.h"
#include "pvtol_params_default.h"

static int closed_loop(const pvtol_params *p, const pvtol_real ref[10], const pvtol_real s[8], pvtol_real ds[8]) {
  pvtol_real w[2];
  int rc = pvtol_controller(p, s, ref, w);
  if (rc != PVTOL_OK) return rc;
  return pvtol_dynamics(p, s, w, ds);
}

static int rk4_step(const pvtol_params *p, const pvtol_real ref[10], pvtol_real s[8], pvtol_real h) {
  pvtol_real k1[8], k2[8], k3[8], k4[8], tmp[8];
  int i;
  int rc;
  if ((rc = closed_loop(p, ref, s, k1)) != PVTOL_OK) return rc;
  for (i = 0; i < 8; ++i) tmp[i] = s[i] + h / 2 * k1[i];
  if ((rc = closed_loop(p, ref, tmp, k2)) != PVTOL_OK) return rc;
  for (i = 0; i < 8; ++i) tmp[i] = s[i] + h / 2 * k2[i];
  if ((rc = closed_loop(p, ref, tmp, k3)) != PVTOL_OK) return rc;
  for (i = 0; i < 8; ++i) tmp[i] = s[i] + h * k3[i];
  if ((rc = closed_loop(p, ref, tmp, k4)) != PVTOL_OK) return rc;
  for (i = 0; i < 8; ++i) s[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  return PVTOL_OK;
}

static int parse_positive(const char *text, double *value) {
  char *end;
  double v = strtod(text, &end);
  if (end == text || *end != '\0' || !(v > 0) || !isfinite(v)) return 0;
  *value = v;
  return 1;
}

int main(int argc, char **argv) {
  static const char *const names[8] = {"x", "x'", "z", "z'", "theta", "theta'", "u", "u'"};
  const pvtol_params p = PVTOL_PARAMS_DEFAULT;
  const pvtol_real ref[10] = {-1, 1.5, 0, 0, 0, 0, 0, 0, 0, 0};
  pvtol_real s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  double dt = 1e-3;
  double t_final = 25.0;
  long steps;
  long k;
  int i;
  if (argc > 3 || (argc > 1 && !parse_positive(argv[1], &dt)) || (argc > 2 && !parse_positive(argv[2], &t_final))) {
    fprintf(stderr, "closed_loop: error: usage: closed_loop [dt [t_final]] with positive numbers\n");
    return 2;
  }
  s[6] = p.m * p.g; /* hover thrust */
  steps = lround(t_final / dt);
  dt = t_final / (double)steps;
  for (k = 0; k < steps; ++k) {
    int rc = rk4_step(&p, ref, s, (pvtol_real)dt);
    if (rc != PVTOL_OK) {
      fprintf(stderr, "closed_loop: error: the library returned %d at t = %.6g s\n", rc, (double)k * dt);
      return 3;
    }
  }
  printf("t %.17g\n", (double)steps * dt);
  for (i = 0; i < 8; ++i) printf("%s %.17g\n", names[i], (double)s[i]);
  return 0;
}
