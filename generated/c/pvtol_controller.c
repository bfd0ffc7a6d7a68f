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

#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error "pvtol_controller.c needs IEEE NaN and infinity: do not compile it with -ffast-math or -ffinite-math-only"
#endif

/* The float build calls the float functions by name (no <tgmath.h>: newlib's cannot be used on Cortex-M). */
#ifdef PVTOL_FLOAT
#define PVTOL_FABS fabsf
#else
#define PVTOL_FABS fabs
#endif

#define PVTOL_CONTROLLER_INTERNAL
#include "pvtol_casadi_kernels.h"

/* The kernels take the parameters as one vector, m, J, g, k_tra[4], k_alt[4], and as their last argument
   the reciprocals 1/m, 1/J (each kernel multiplies by them instead of dividing: docs/c-api.md). */
#define PVTOL_N_KERNEL_PARAMS 11

/* Why one test of the results suffices (docs/c-api.md, "Guards"): NaN and infinity propagate through +, -,
 * *, sin and cos, and are lost only as a divisor (x / inf = 0). Every input reaches a result without passing
 * through a divisor other than m or J (checked positive and normal first), so a non-finite input makes that result
 * non-finite, and the test of the results reports a non-finite input and an overflow alike. Inputs that
 * reach no result (the gains and u_eps in pvtol_flat_state and pvtol_dynamics, x and z in pvtol_dynamics) are
 * checked on their own.
 * On the success path every branch falls through, whatever the data. */

/* 1 if all n values are finite. */
static inline int pvtol_all_finite(const pvtol_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) return 0;
  }
  return 1;
}

/* The PVTOL_ERR_PARAM checks of the parameter struct: m, J, g positive normal numbers (not zero, subnormal,
   infinite or NaN: a subnormal m or J would make the reciprocal 1/m or 1/J overflow), u_eps not negative. */
static inline int pvtol_params_invalid(const pvtol_params *p) {
  /* A NaN u_eps is not negative: it is PVTOL_ERR_NONFINITE, reported by the later checks. */
  return !(isnormal(p->m) && p->m > 0) || !(isnormal(p->J) && p->J > 0) || !(isnormal(p->g) && p->g > 0) ||
         p->u_eps < 0;
}

/* 1 if the gains and u_eps are finite. */
static inline int pvtol_gains_finite(const pvtol_params *p) {
  return pvtol_all_finite(p->k_tra, 4) && pvtol_all_finite(p->k_alt, 4) && isfinite(p->u_eps);
}

static inline void pvtol_pack(const pvtol_params *p, pvtol_real pv[PVTOL_N_KERNEL_PARAMS], pvtol_real rcp[2]) {
  int i;
  rcp[0] = 1 / p->m;
  rcp[1] = 1 / p->J;
  pv[0] = p->m;
  pv[1] = p->J;
  pv[2] = p->g;
  for (i = 0; i < 4; ++i) {
    pv[3 + i] = p->k_tra[i];
    pv[7 + i] = p->k_alt[i];
  }
}

int pvtol_controller(const pvtol_params *p, const pvtol_real state[8], const pvtol_real ref[10],
                     pvtol_real out[2]) {
  pvtol_real pv[PVTOL_N_KERNEL_PARAMS];
  pvtol_real rcp[2];
  pvtol_real result[2];
  const pvtol_real *arg[4];
  pvtol_real *res[1];
  if (!p || !state || !ref || !out) return PVTOL_ERR_PARAM;
  if (pvtol_params_invalid(p)) return PVTOL_ERR_PARAM;
  /* Corollary 1: E(u, theta) is singular at u = 0, and tau carries a 1/u. The test also fails for a NaN u
     or u_eps and for u_eps = +inf; a non-finite input takes precedence over the singularity. */
  if (!(PVTOL_FABS(state[6]) > p->u_eps)) {
    return pvtol_gains_finite(p) && pvtol_all_finite(state, 8) && pvtol_all_finite(ref, 10)
               ? PVTOL_ERR_SINGULAR
               : PVTOL_ERR_NONFINITE;
  }
  /* Here u_eps is finite (|u| exceeds it), and every gain, state and ref value reaches u'' (result[0])
     through +, -, *, sin, cos and division by m only: the test of the result covers them. */
  pvtol_pack(p, pv, rcp);
  arg[0] = state;
  arg[1] = ref;
  arg[2] = pv;
  arg[3] = rcp;
  res[0] = result;
  pvtol_cg_controller_eval(arg, res, 0, 0, 0);
  /* A non-finite input, or an overflow of finite ones (|u| just above u_eps, huge gains): not passed on. */
  if (!isfinite(result[0]) || !isfinite(result[1])) return PVTOL_ERR_NONFINITE;
  out[0] = result[0];
  out[1] = result[1];
  return PVTOL_OK;
}

int pvtol_flat_state(const pvtol_params *p, const pvtol_real state[8], pvtol_real xi[8]) {
  pvtol_real pv[PVTOL_N_KERNEL_PARAMS];
  pvtol_real rcp[2];
  pvtol_real result[8];
  const pvtol_real *arg[3];
  pvtol_real *res[1];
  int i;
  if (!p || !state || !xi) return PVTOL_ERR_PARAM;
  if (pvtol_params_invalid(p)) return PVTOL_ERR_PARAM;
  if (!pvtol_gains_finite(p)) return PVTOL_ERR_NONFINITE;
  pvtol_pack(p, pv, rcp);
  arg[0] = state;
  arg[1] = pv;
  arg[2] = rcp;
  res[0] = result;
  pvtol_cg_flat_state_eval(arg, res, 0, 0, 0);
  /* Every state value reaches a result: x, z and their rates directly, theta and u through x'' and z'',
     u' and theta' through x''' and z'''. */
  if (!pvtol_all_finite(result, 8)) return PVTOL_ERR_NONFINITE;
  for (i = 0; i < 8; ++i) xi[i] = result[i];
  return PVTOL_OK;
}

int pvtol_dynamics(const pvtol_params *p, const pvtol_real state[8], const pvtol_real input[2],
                   pvtol_real dstate[8]) {
  pvtol_real pv[PVTOL_N_KERNEL_PARAMS];
  pvtol_real rcp[2];
  pvtol_real result[8];
  const pvtol_real *arg[4];
  pvtol_real *res[1];
  int i;
  if (!p || !state || !input || !dstate) return PVTOL_ERR_PARAM;
  if (pvtol_params_invalid(p)) return PVTOL_ERR_PARAM;
  /* The positions x and z reach no derivative. */
  if (!pvtol_gains_finite(p) || !isfinite(state[0]) || !isfinite(state[2])) return PVTOL_ERR_NONFINITE;
  pvtol_pack(p, pv, rcp);
  arg[0] = state;
  arg[1] = input;
  arg[2] = pv;
  arg[3] = rcp;
  res[0] = result;
  pvtol_cg_dynamics_eval(arg, res, 0, 0, 0);
  /* Every other state value and both inputs reach a result (u'' is dstate[7], tau enters as tau / J). */
  if (!pvtol_all_finite(result, 8)) return PVTOL_ERR_NONFINITE;
  for (i = 0; i < 8; ++i) dstate[i] = result[i];
  return PVTOL_OK;
}
