/* Test harness: runs the three library functions on records read from stdin, for the sanitizer and
 * valgrind builds (which cannot be loaded into the Python process).
 *
 * stdin:  double n, double sentinel, then n records of 32 doubles: params (m, J, g, k_tra[4], k_alt[4],
 *         u_eps), state[8], ref[10], input[2].
 * stdout: n records of 21 doubles: the three return codes, out[2], xi[8], dstate[8]; every output buffer is
 *         filled with the sentinel before its call.
 * Exit status 0, or 1 on an I/O error, 2 if a NULL-pointer call does not return PVTOL_ERR_PARAM.
 */
#include <stdio.h>
#include <stdlib.h>

#include "pvtol_controller.h"

#define N_IN 32
#define N_OUT 21

static int read_doubles(double *v, size_t n) { return fread(v, sizeof *v, n, stdin) == n; }

static void to_params(const double *v, pvtol_params *p) {
  int i;
  p->m = (pvtol_real)v[0];
  p->J = (pvtol_real)v[1];
  p->g = (pvtol_real)v[2];
  for (i = 0; i < 4; ++i) {
    p->k_tra[i] = (pvtol_real)v[3 + i];
    p->k_alt[i] = (pvtol_real)v[7 + i];
  }
  p->u_eps = (pvtol_real)v[11];
}

static int null_checks(const pvtol_params *p, const pvtol_real *s, const pvtol_real *r, const pvtol_real *w) {
  pvtol_real out[8];
  int bad = 0;
  bad |= pvtol_controller(NULL, s, r, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_controller(p, NULL, r, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_controller(p, s, NULL, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_controller(p, s, r, NULL) != PVTOL_ERR_PARAM;
  bad |= pvtol_flat_state(NULL, s, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_flat_state(p, NULL, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_flat_state(p, s, NULL) != PVTOL_ERR_PARAM;
  bad |= pvtol_dynamics(NULL, s, w, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_dynamics(p, NULL, w, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_dynamics(p, s, NULL, out) != PVTOL_ERR_PARAM;
  bad |= pvtol_dynamics(p, s, w, NULL) != PVTOL_ERR_PARAM;
  return bad;
}

int main(void) {
  double head[2];
  double rec[N_IN];
  double res[N_OUT];
  long n;
  long k;
  int i;
  if (!read_doubles(head, 2)) return 1;
  n = (long)head[0];
  for (k = 0; k < n; ++k) {
    pvtol_params p;
    /* Exactly sized arrays, so the sanitizers see any out-of-bounds access by the library. */
    pvtol_real *state = malloc(8 * sizeof *state);
    pvtol_real *ref = malloc(10 * sizeof *ref);
    pvtol_real *input = malloc(2 * sizeof *input);
    pvtol_real *out = malloc(2 * sizeof *out);
    pvtol_real *xi = malloc(8 * sizeof *xi);
    pvtol_real *ds = malloc(8 * sizeof *ds);
    if (!state || !ref || !input || !out || !xi || !ds || !read_doubles(rec, N_IN)) return 1;
    to_params(rec, &p);
    for (i = 0; i < 8; ++i) state[i] = (pvtol_real)rec[12 + i];
    for (i = 0; i < 10; ++i) ref[i] = (pvtol_real)rec[20 + i];
    for (i = 0; i < 2; ++i) input[i] = (pvtol_real)rec[30 + i];
    for (i = 0; i < 2; ++i) out[i] = (pvtol_real)head[1];
    for (i = 0; i < 8; ++i) xi[i] = ds[i] = (pvtol_real)head[1];
    res[0] = pvtol_controller(&p, state, ref, out);
    res[1] = pvtol_flat_state(&p, state, xi);
    res[2] = pvtol_dynamics(&p, state, input, ds);
    for (i = 0; i < 2; ++i) res[3 + i] = out[i];
    for (i = 0; i < 8; ++i) res[5 + i] = xi[i];
    for (i = 0; i < 8; ++i) res[13 + i] = ds[i];
    if (k == 0 && null_checks(&p, state, ref, input)) return 2;
    if (fwrite(res, sizeof *res, N_OUT, stdout) != N_OUT) return 1;
    free(state);
    free(ref);
    free(input);
    free(out);
    free(xi);
    free(ds);
  }
  return 0;
}
