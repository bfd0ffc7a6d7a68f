/* bench_main.c: ns per call of the generated pvtol_controller and of the hand-written baseline.
 *
 * usage: bench_main CALLS REPEATS
 * Both are called through the same function pointer from the same loop, on 256 distinct states and
 * references near the paper's manoeuvre (so branch predictors and caches see the same thing), with the
 * order alternating between repeats. Prints, per variant, "name min_ns median_ns" (ns per call), then
 * "paired_ratio <median over repeats of generated/hand-written in adjacent windows>" and
 * "check <max |generated - hand-written| / (1 + |hand-written|)>" over the 256 inputs.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "pvtol_controller.h"
#include "pvtol_params_default.h"

int hw_controller(const pvtol_params *p, const pvtol_real s[8], const pvtol_real r[10], pvtol_real out[2]);

typedef int (*controller_fn)(const pvtol_params *, const pvtol_real *, const pvtol_real *, pvtol_real *);

#define N_INPUTS 256
#define MAX_REPEATS 1001

static pvtol_real states[N_INPUTS][8];
static pvtol_real refs[N_INPUTS][10];

/* Loop and call overhead alone: the same signature, no work. */
static int empty_controller(const pvtol_params *p, const pvtol_real *s, const pvtol_real *r, pvtol_real *out) {
  (void)p;
  (void)r;
  out[0] = s[0];
  out[1] = s[1];
  return 0;
}

static double uniform(unsigned long *seed) {
  *seed = (*seed * 6364136223846793005UL + 1442695040888963407UL) & 0xffffffffffffUL;
  return (double)(*seed >> 16) / 4294967296.0 * 2.0 - 1.0;
}

static double now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static double time_once(controller_fn f, const pvtol_params *p, long calls, double *sink) {
  pvtol_real out[2] = {0, 0};
  double acc = 0;
  int rc = 0;
  long i;
  double t0 = now_ns();
  for (i = 0; i < calls; ++i) {
    rc |= f(p, states[i & (N_INPUTS - 1)], refs[i & (N_INPUTS - 1)], out);
    acc += (double)out[0];
  }
  *sink += acc + rc;
  return (now_ns() - t0) / (double)calls;
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int main(int argc, char **argv) {
  static const char *const names[3] = {"generated", "handwritten", "empty"};
  const controller_fn fns[3] = {pvtol_controller, hw_controller, empty_controller};
  const pvtol_params p = PVTOL_PARAMS_DEFAULT;
  double times[3][MAX_REPEATS];
  double ratios[MAX_REPEATS];
  double sink = 0, maxdiff = 0;
  unsigned long seed = 12345;
  long calls;
  int repeats, k, j, i;
  if (argc != 3 || (calls = atol(argv[1])) <= 0 || (repeats = atoi(argv[2])) <= 0 || repeats > MAX_REPEATS) {
    fprintf(stderr, "bench_main: error: usage: bench_main CALLS REPEATS (1..%d)\n", MAX_REPEATS);
    return 2;
  }
  for (k = 0; k < N_INPUTS; ++k) {
    /* Around the Section 4 manoeuvre: |theta| < 0.5, thrust 0.5..1.5 m g, modest rates and errors. */
    for (i = 0; i < 8; ++i) states[k][i] = (pvtol_real)uniform(&seed);
    states[k][4] = (pvtol_real)(0.5 * uniform(&seed));
    states[k][6] = (pvtol_real)(p.m * p.g * (1.0 + 0.5 * uniform(&seed)));
    for (i = 0; i < 10; ++i) refs[k][i] = (pvtol_real)uniform(&seed);
  }
  for (k = 0; k < N_INPUTS; ++k) {
    pvtol_real a[2], b[2];
    if (pvtol_controller(&p, states[k], refs[k], a) != PVTOL_OK || hw_controller(&p, states[k], refs[k], b) != 0) {
      fprintf(stderr, "bench_main: error: a benchmark input was rejected\n");
      return 3;
    }
    for (i = 0; i < 2; ++i) {
      double d = fabs((double)a[i] - (double)b[i]) / (1.0 + fabs((double)b[i]));
      if (d > maxdiff) maxdiff = d;
    }
  }
  time_once(fns[0], &p, calls / 10 + 1, &sink); /* warm-up */
  time_once(fns[1], &p, calls / 10 + 1, &sink);
  for (j = 0; j < repeats; ++j) {
    for (k = 0; k < 3; ++k) {
      int v = (j % 2 == 0) ? k : 2 - k;
      times[v][j] = time_once(fns[v], &p, calls, &sink);
    }
  }
  /* Paired ratios of adjacent windows: a load change on a shared machine hits both alike. */
  for (j = 0; j < repeats; ++j) ratios[j] = times[0][j] / times[1][j];
  qsort(ratios, (size_t)repeats, sizeof ratios[0], cmp);
  for (k = 0; k < 3; ++k) {
    qsort(times[k], (size_t)repeats, sizeof times[k][0], cmp);
    printf("%s %.4f %.4f\n", names[k], times[k][0], times[k][repeats / 2]);
  }
  printf("paired_ratio %.4f\n", ratios[repeats / 2]);
  printf("check %.3g\n", maxdiff);
  return sink == 42.0 ? 1 : 0; /* use sink so the loops cannot be removed */
}
