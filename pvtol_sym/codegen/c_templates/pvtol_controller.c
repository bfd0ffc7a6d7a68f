/* pvtol_controller.c: the guarded C API over the CasADi-generated kernels.
 *
 * Hand-kept (copied verbatim by `pvtol-sym codegen`); the arithmetic lives in pvtol_casadi_kernels.h,
 * which this file includes so that the whole library is one translation unit and the compiler can inline
 * the kernels into the guards. Every function validates all of its inputs, computes into locals, checks the
 * result, and only then writes the caller's output: on any error the output is left untouched, and inputs
 * may alias outputs.
 */
#include "pvtol_controller.h"

#include <math.h>
#ifdef PVTOL_FLOAT
#include <tgmath.h> /* sin, cos, fabs of a float call sinf, cosf, fabsf: no double arithmetic at all */
#endif

#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error "pvtol_controller.c needs IEEE NaN and infinity: do not compile it with -ffast-math or -ffinite-math-only"
#endif

#define PVTOL_CONTROLLER_INTERNAL
#include "pvtol_casadi_kernels.h"

/* The kernels take the parameters as one vector: m, J, g, k_tra[4], k_alt[4]. */
#define PVTOL_N_KERNEL_PARAMS 11

/* 1 if all n values are finite. No early exit, so the cost does not depend on the data. */
static inline int pvtol_all_finite(const pvtol_real *v, int n) {
  int ok = 1;
  int i;
  for (i = 0; i < n; ++i) ok &= isfinite(v[i]) != 0;
  return ok;
}

/* Check the whole parameter struct (every function does, whatever it uses) and pack the kernel vector. */
static inline int pvtol_check_params(const pvtol_params *p, pvtol_real pv[PVTOL_N_KERNEL_PARAMS]) {
  int i;
  /* Written so that NaN fails: a comparison with NaN is false. */
  if (!(isfinite(p->m) && p->m > 0) || !(isfinite(p->J) && p->J > 0) || !(isfinite(p->g) && p->g > 0)) {
    return PVTOL_ERR_PARAM;
  }
  if (p->u_eps < 0) return PVTOL_ERR_PARAM; /* NaN and +inf fall through to the finiteness check */
  pv[0] = p->m;
  pv[1] = p->J;
  pv[2] = p->g;
  for (i = 0; i < 4; ++i) {
    pv[3 + i] = p->k_tra[i];
    pv[7 + i] = p->k_alt[i];
  }
  if (!pvtol_all_finite(pv + 3, 8) || !isfinite(p->u_eps)) return PVTOL_ERR_NONFINITE;
  return PVTOL_OK;
}

int pvtol_controller(const pvtol_params *p, const pvtol_real state[8], const pvtol_real ref[10],
                     pvtol_real out[2]) {
  pvtol_real pv[PVTOL_N_KERNEL_PARAMS];
  pvtol_real result[2];
  const pvtol_real *arg[3];
  pvtol_real *res[1];
  int rc;
  if (!p || !state || !ref || !out) return PVTOL_ERR_PARAM;
  rc = pvtol_check_params(p, pv);
  if (rc != PVTOL_OK) return rc;
  if (!pvtol_all_finite(state, 8) || !pvtol_all_finite(ref, 10)) return PVTOL_ERR_NONFINITE;
  /* Corollary 1: E(u, theta) is singular at u = 0, and tau carries a 1/u. */
  if (fabs(state[6]) <= p->u_eps) return PVTOL_ERR_SINGULAR;
  arg[0] = state;
  arg[1] = ref;
  arg[2] = pv;
  res[0] = result;
  pvtol_cg_controller_eval(arg, res, 0, 0, 0);
  /* Finite inputs can still overflow (|u| just above u_eps, huge gains): report it, do not pass inf on. */
  if (!pvtol_all_finite(result, 2)) return PVTOL_ERR_NONFINITE;
  out[0] = result[0];
  out[1] = result[1];
  return PVTOL_OK;
}

int pvtol_flat_state(const pvtol_params *p, const pvtol_real state[8], pvtol_real xi[8]) {
  pvtol_real pv[PVTOL_N_KERNEL_PARAMS];
  pvtol_real result[8];
  const pvtol_real *arg[2];
  pvtol_real *res[1];
  int rc;
  int i;
  if (!p || !state || !xi) return PVTOL_ERR_PARAM;
  rc = pvtol_check_params(p, pv);
  if (rc != PVTOL_OK) return rc;
  if (!pvtol_all_finite(state, 8)) return PVTOL_ERR_NONFINITE;
  arg[0] = state;
  arg[1] = pv;
  res[0] = result;
  pvtol_cg_flat_state_eval(arg, res, 0, 0, 0);
  if (!pvtol_all_finite(result, 8)) return PVTOL_ERR_NONFINITE;
  for (i = 0; i < 8; ++i) xi[i] = result[i];
  return PVTOL_OK;
}

int pvtol_dynamics(const pvtol_params *p, const pvtol_real state[8], const pvtol_real input[2],
                   pvtol_real dstate[8]) {
  pvtol_real pv[PVTOL_N_KERNEL_PARAMS];
  pvtol_real result[8];
  const pvtol_real *arg[3];
  pvtol_real *res[1];
  int rc;
  int i;
  if (!p || !state || !input || !dstate) return PVTOL_ERR_PARAM;
  rc = pvtol_check_params(p, pv);
  if (rc != PVTOL_OK) return rc;
  if (!pvtol_all_finite(state, 8) || !pvtol_all_finite(input, 2)) return PVTOL_ERR_NONFINITE;
  arg[0] = state;
  arg[1] = input;
  arg[2] = pv;
  res[0] = result;
  pvtol_cg_dynamics_eval(arg, res, 0, 0, 0);
  if (!pvtol_all_finite(result, 8)) return PVTOL_ERR_NONFINITE;
  for (i = 0; i < 8; ++i) dstate[i] = result[i];
  return PVTOL_OK;
}
