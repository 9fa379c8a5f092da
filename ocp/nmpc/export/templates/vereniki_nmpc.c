/* The NMPC's driver: the control flow of ocp/nmpc/controller.py and ocp/nmpc/phases.py
 * (real-time mode) and the command guard of ocp/guard.py around the CasADi-generated
 * Functions. Each block names the Python method it follows; the numbers (sizes, scales,
 * bounds, thresholds) come from vn_generated.h, written by the export. */
#include <math.h>
#include <float.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "vereniki_nmpc.h"
#include "vn_generated.h"
#include "vn_pool_impl.h"

#define casadi_real double
#define casadi_int long long int

/* the generated Functions' entry points */
#define VN_DECLARE(tag, sym) \
  int sym(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem); \
  int sym##_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w); \
  int sym##_checkout(void); \
  void sym##_release(int mem); \
  void sym##_incref(void); \
  void sym##_decref(void);
VN_FUNCTIONS(VN_DECLARE)

#define VN_TAG(tag, sym) VN_F_##tag,
enum { VN_FUNCTIONS(VN_TAG) VN_NFN };

typedef struct {
  int (*eval)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
  int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
  int (*checkout)(void);
  void (*release)(int);
  void (*incref)(void);
  void (*decref)(void);
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real* w;
  int mem;
} vn_fn;

/* the outputs of an OCP Function (ocp.nmpc.layout.FUNCTION_OUTPUTS) */
typedef struct {
  double w[VN_NW], lam_x[VN_NW], lam_g[VN_NG], u_plan[VN_NU * VN_N], x_plan[VN_NX * (VN_N + 1)];
  double cost, viol, kkt, J[VN_NJ];
  int error;
} vn_out;

/* ocp.nmpc.phases.Prepared */
typedef struct {
  int valid, age;
  long sol;
  double d[VN_ND];
  int has_w0, has_qp;
  double w0[VN_NW], lam_x[VN_NW], lam_g[VN_NG], qp[VN_NQP], J[VN_NJ];
  double time_s;
} vn_prepared;

struct vn_controller {
  vn_config cfg;
  vn_fn fn[VN_NFN];
  int has_warm; long sol, sol_counter;          /* ms.WarmStart, the identity of its solution */
  double w[VN_NW], lam_x[VN_NW], lam_g[VN_NG];
  int has_plan; double plan[VN_N * VN_NU];      /* NMPC._plan (N rows of 6) */
  int age, failures;
  int inexact;               /* the last step applied its last real-time iterate */
  int has_x_last; double x_last[VN_NX];
  vn_prepared prep;
  int has_applied; double applied[VN_NU];
  int has_last_target; double last_d[VN_ND], last_J[VN_NJ];
  double z[VN_NZ], P[VN_NZ * VN_NZ];           /* the EKF */
  vn_out out[2];
  double w0[VN_NW], zeros_w[VN_NW], zeros_g[VN_NG], scratch[VN_NW];
  double X[(VN_N + 1) * VN_NX], U[VN_N * VN_NU];
  double env_lo[18], env_hi[18];
  vn_pool pool;
  long allocated;
  int fail_solvers;
};

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double) ts.tv_sec + 1e-9 * (double) ts.tv_nsec;
}

static double wrap_to_pi(double a) { return atan2(sin(a), cos(a)); }

static int all_finite(const double* v, int n) {
  int i;
  for (i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
  return 1;
}

/* one call of a generated Function; nonzero when it failed (hpipm's QP, fatrop ...) */
static int call(vn_controller* c, int k, const double** in, int n_in, double** out, int n_out) {
  vn_fn* f = &c->fn[k];
  int i, ret;
  for (i = 0; i < n_in; ++i) f->arg[i] = in[i];
  for (i = 0; i < n_out; ++i) f->res[i] = out[i];
  vn_pool_active = &c->pool;
  ret = f->eval(f->arg, f->res, f->iw, f->w, f->mem);
  vn_pool_active = NULL;
  return ret;
}

/* --- the EKF (ocp.nmpc.observer.DisturbanceEKF) ---------------------------------------- */
static void ekf_reset(vn_controller* c, const double* x0) {
  int i;
  memset(c->z, 0, sizeof c->z);
  memset(c->P, 0, sizeof c->P);
  for (i = 0; i < VN_NX; ++i) c->z[i] = x0 ? x0[i] : 0.0;
  for (i = 0; i < VN_NZ; ++i) c->P[i * VN_NZ + i] = VN_P0_DIAG[i];
}

static void ekf_time_update(vn_controller* c, const double* u) {   /* DisturbanceEKF.predict */
  double zn[VN_NZ], Pn[VN_NZ * VN_NZ];
  const double* in[4] = {c->z, c->P, u, VN_Q_DIAG};
  double* out[2] = {zn, Pn};
  int i, j;
  if (call(c, VN_F_ekf_predict, in, 4, out, 2) != 0) return;
  if (!all_finite(zn, VN_NZ) || !all_finite(Pn, VN_NZ * VN_NZ)) return;
  memcpy(c->z, zn, sizeof zn);
  for (i = 0; i < VN_NZ; ++i)
    for (j = 0; j < VN_NZ; ++j) c->P[i + VN_NZ * j] = 0.5 * (Pn[i + VN_NZ * j] + Pn[j + VN_NZ * i]);
}

static void ekf_measurement_update(vn_controller* c, const double* y) {    /* DisturbanceEKF.update */
  double zn[VN_NZ], Pn[VN_NZ * VN_NZ];
  const double* in[3] = {c->z, c->P, y};
  double* out[2] = {zn, Pn};
  if (call(c, VN_F_ekf_update, in, 3, out, 2) != 0) return;
  memcpy(c->z, zn, sizeof zn);
  memcpy(c->P, Pn, sizeof Pn);
}

/* --- the layout and the warm start (ocp.nmpc.multiple_shooting.StageLayout) ------------ */
#define VN_STAGE (VN_NX + VN_NU)
#define VN_GSTAGE (VN_NX + VN_NPATH)

/* shift_primal(w, None, m): unpack, shift_stages (the tail through the model), pack */
static void shift_primal(vn_controller* c, const double* w, int m, double* out) {
  double* X = c->X; double* U = c->U;
  double zero_d[VN_ND] = {0.0, 0.0, 0.0};
  int k, i;
  for (k = 0; k <= VN_N; ++k)
    for (i = 0; i < VN_NX; ++i) X[k * VN_NX + i] = w[k * VN_STAGE + i] * VN_X_SCALE[i];
  for (k = 0; k < VN_N; ++k)
    for (i = 0; i < VN_NU; ++i) U[k * VN_NU + i] = w[k * VN_STAGE + VN_NX + i] * VN_U_SCALE[i];
  if (m > 0) {
    if (m > VN_N) m = VN_N;
    memmove(U, U + m * VN_NU, sizeof(double) * (VN_N - m) * VN_NU);
    for (k = VN_N - m; k < VN_N; ++k) memcpy(U + k * VN_NU, U + (VN_N - 1) * VN_NU, sizeof(double) * VN_NU);
    /* the last command repeated: U[N-1] of the shifted arrays is the old last */
    memmove(X, X + m * VN_NX, sizeof(double) * (VN_N + 1 - m) * VN_NX);
    for (k = VN_N + 1 - m; k <= VN_N; ++k) {
      const double* in[3] = {X + (k - 1) * VN_NX, U + (k - 1) * VN_NU, zero_d};
      double* res[1] = {X + k * VN_NX};
      call(c, VN_F_rk4, in, 3, res, 1);
    }
  }
  for (k = 0; k < VN_N; ++k) {
    for (i = 0; i < VN_NX; ++i) out[k * VN_STAGE + i] = X[k * VN_NX + i] / VN_X_SCALE[i];
    for (i = 0; i < VN_NU; ++i) out[k * VN_STAGE + VN_NX + i] = U[k * VN_NU + i] / VN_U_SCALE[i];
  }
  for (i = 0; i < VN_NX; ++i) out[VN_N * VN_STAGE + i] = X[VN_N * VN_NX + i] / VN_X_SCALE[i];
}

/* shift_dual(lam_x, lam_g, m) */
static void shift_dual(const double* lx, const double* lg, int m, double* olx, double* olg) {
  int k;
  if (m <= 0) {
    memcpy(olx, lx, sizeof(double) * VN_NW);
    memcpy(olg, lg, sizeof(double) * VN_NG);
    return;
  }
  if (m > VN_N) m = VN_N;
  for (k = 0; k < VN_N; ++k) {
    int src = k + m < VN_N ? k + m : VN_N - 1;
    memcpy(olx + k * VN_STAGE, lx + src * VN_STAGE, sizeof(double) * VN_STAGE);
    memcpy(olg + k * VN_GSTAGE, lg + src * VN_GSTAGE, sizeof(double) * VN_GSTAGE);
  }
  memcpy(olx + VN_N * VN_STAGE, lx + VN_N * VN_STAGE, sizeof(double) * VN_NX);
  memset(olx, 0, sizeof(double) * VN_NX);
}

/* NMPCProblem.initial_guess: the state held, jets idling at their angles */
static void initial_guess(const double* x0, double* w) {
  double xs[VN_NX];
  int k, i;
  memcpy(xs, x0, sizeof xs);
  xs[3] = xs[4] = xs[5] = 0.0;
  xs[6] = xs[7] = xs[8] = VN_J_MIN;
  for (k = 0; k <= VN_N; ++k) {
    const double* x = k == 0 ? x0 : xs;
    for (i = 0; i < VN_NX; ++i) w[k * VN_STAGE + i] = x[i] / VN_X_SCALE[i];
  }
  for (k = 0; k < VN_N; ++k) {
    double u[VN_NU] = {VN_J_MIN, VN_J_MIN, VN_J_MIN, x0[9], x0[10], x0[11]};
    for (i = 0; i < VN_NU; ++i) w[k * VN_STAGE + VN_NX + i] = u[i] / VN_U_SCALE[i];
  }
}

/* --- the phases (ocp.nmpc.phases.RealTimePhases) ---------------------------------------- */
static void time_update(vn_controller* c) {
  if (c->has_applied && VN_HAS_OBSERVER) ekf_time_update(c, c->applied);
  c->has_applied = 0;
}

static void disturbance(const vn_controller* c, double* d) {
  int i;
  for (i = 0; i < VN_ND; ++i) d[i] = VN_HAS_OBSERVER ? c->z[VN_NX + i] : 0.0;
}

static void target_of(vn_controller* c, const double* d, double* J) {   /* _target_of */
  if (c->has_last_target && c->last_d[0] == d[0] && c->last_d[1] == d[1] && c->last_d[2] == d[2]) {
    memcpy(J, c->last_J, sizeof(double) * VN_NJ);
    return;
  }
  {
    const double* in[2] = {c->cfg.eta_ref, d};
    double* out[1] = {J};
    call(c, VN_F_target, in, 2, out, 1);
  }
}

int vn_prepare(vn_controller* c) {
  double t0 = now_s();
  vn_prepared* p = &c->prep;
  time_update(c);
  disturbance(c, p->d);
  p->valid = 1; p->age = c->age; p->sol = c->sol;
  p->has_w0 = p->has_qp = 0;
  if (c->has_warm) {
    int age = c->age + VN_SHIFT;
    shift_primal(c, c->w, age, p->w0);
    shift_dual(c->lam_x, c->lam_g, age, p->lam_x, p->lam_g);
    p->has_w0 = 1;
    if (all_finite(p->w0, VN_NW)) {
      const double* in[6];
      double* out[1] = {p->qp};
      target_of(c, p->d, p->J);
      in[0] = c->cfg.eta_ref; in[1] = p->d; in[2] = p->J; in[3] = p->w0; in[4] = p->lam_g;
      in[5] = VN_POSE_WEIGHTS;
      p->has_qp = call(c, VN_F_prepare, in, 6, out, 1) == 0;
    }
  }
  p->time_s = now_s() - t0;
  return 0;
}

/* --- the solves (NMPC._solve, _call, _judge) --------------------------------------------- */
static void failed_out(vn_out* o) {                          /* _failed_call */
  int i;
  for (i = 0; i < VN_NW; ++i) o->w[i] = NAN;
  for (i = 0; i < VN_NU * VN_N; ++i) o->u_plan[i] = NAN;
  o->cost = o->viol = o->kkt = NAN;
  o->error = 1;
}

static double* out_list(vn_out* o, double** res) {
  res[0] = o->w; res[1] = o->lam_x; res[2] = o->lam_g; res[3] = o->u_plan; res[4] = o->x_plan;
  res[5] = &o->cost; res[6] = &o->viol; res[7] = &o->kkt; res[8] = o->J;
  return res[0];
}

/* an OCP Function (x0, eta_ref, d_hat, w0, lam_x0, lam_g0, pose_weights) */
static void call_ocp(vn_controller* c, int k, const double* x0, const double* d, const double* w0,
                     const double* lx, const double* lg, vn_out* o) {
  const double* in[7] = {x0, c->cfg.eta_ref, d, w0, lx ? lx : c->zeros_w, lg ? lg : c->zeros_g,
                         VN_POSE_WEIGHTS};
  double* res[9];
  out_list(o, res);
  o->error = 0;
  if (c->fail_solvers || call(c, k, in, 7, res, 9) != 0) failed_out(o);
}

/* the feedback Function on the prepared QP (_feedback_qp) */
static void call_feedback(vn_controller* c, const double* x0, const double* d, vn_out* o) {
  const vn_prepared* p = &c->prep;
  const double* in[10] = {x0, p->d, d, c->cfg.eta_ref, VN_POSE_WEIGHTS, p->J, p->qp, p->w0,
                          p->lam_x, p->lam_g};
  double* res[9];
  out_list(o, res);
  o->error = 0;
  if (c->fail_solvers || call(c, VN_F_feedback, in, 10, res, 9) != 0) failed_out(o);
}

/* _judge of a generated solver (no statistics); returns ok, sets why */
static int judge(const vn_out* o, int rti, const char** why) {
  if (o->error) { *why = "exception"; return 0; }
  if (!all_finite(o->w, VN_NW) || !all_finite(o->u_plan, VN_NU * VN_N) || !isfinite(o->viol)) {
    *why = "nonfinite"; return 0;
  }
  if (rti) {
    int ok = o->viol <= VN_RTI_ACCEPT_VIOLATION;
    *why = ok ? "real_time" : "violation";
    return ok;
  }
  if (o->viol <= VN_ACCEPT_VIOLATION && isfinite(o->kkt) && o->kkt <= VN_MAX_KKT) {
    *why = "solved"; return 1;
  }
  *why = o->viol > VN_ACCEPT_VIOLATION ? "violation" : "not_stationary";
  return 0;
}

/* _check_guess: why the solver must not start, or NULL */
static const char* check_guess(vn_controller* c, const double* x0, const double* d, const double* w0,
                               int finite, char* buf, size_t n) {
  double big = -1.0, par[VN_NP], f, g[VN_NG];
  int i, at = 0;
  for (i = 0; i < VN_NX; ++i) {
    double z = fabs(x0[i] / VN_X_SCALE[i]);
    if (z > big || (isnan(z) && !isnan(big))) { big = z; at = i; }
    if (isnan(z)) break;
  }
  if (big > VN_STATE_RANGE) {
    snprintf(buf, n, "state_out_of_range (x0[%d]=%.3g is beyond the OCP's range %g x %g; the "
             "solver was not started)", at, x0[at], VN_STATE_RANGE, VN_X_SCALE[at]);
    return buf;
  }
  if (!finite) return NULL;
  memcpy(par, x0, sizeof(double) * VN_NX);
  memcpy(par + VN_NX, c->cfg.eta_ref, sizeof(double) * 3);
  memcpy(par + VN_NX + 3, d, sizeof(double) * VN_ND);
  {
    const double* in[2] = {c->cfg.eta_ref, d};
    double* out[1] = {par + VN_NX + 3 + VN_ND};
    call(c, VN_F_target, in, 2, out, 1);
  }
  memcpy(par + VN_NX + 3 + VN_ND + VN_NJ, VN_POSE_WEIGHTS, sizeof(double) * VN_NPW);
  {
    const double* in[2] = {w0, par};
    double* out_f[1] = {&f};
    double* out_g[1] = {g};
    int bad = call(c, VN_F_f, in, 2, out_f, 1) != 0 || call(c, VN_F_g, in, 2, out_g, 1) != 0;
    if (bad || !isfinite(f) || !all_finite(g, VN_NG)) {
      snprintf(buf, n, "nonfinite_guess (cost or constraints overflow at the initial guess; the "
               "solver was not started)");
      return buf;
    }
  }
  return NULL;
}

/* a rescue from the cold guess (NMPC._solve's COLD_GUESS candidate), not a Function index */
#define VN_COLD_GUESS (-1)

/* NMPC._solve in the real-time mode: the prepared QP (or the unsplit step), a further SQP
 * step while the plan violates the constraints, the last one applied while within
 * VN_RTI_LAST_VIOLATION, else the rescue, once more from the cold guess.
 * Returns the accepted output or NULL; reason says why. */
static vn_out* solve(vn_controller* c, const double* x0, const double* d, char* reason,
                     int* iterations, int* rescued) {
  const vn_prepared* p = &c->prep;
  int split = p->has_qp, n_seq, s, ok = 0, cur = 0, i;
  int seq[3];
  const char* why = "no solver ran";
  const double *lx = NULL, *lg = NULL;
  double* w0 = c->w0;
  char refused[VN_REASON_LEN];
  vn_out* o = NULL;
  *iterations = 0; *rescued = 0;
  if (!c->has_warm) {
    initial_guess(x0, w0);
    seq[0] = VN_F_rescue; n_seq = 1;
  } else {
    memcpy(w0, p->w0, sizeof(double) * VN_NW);
    for (i = 0; i < VN_NX; ++i) w0[i] = x0[i] / VN_X_SCALE[i];
    lx = p->lam_x; lg = p->lam_g;
    seq[0] = VN_F_rti; seq[1] = VN_F_rescue; seq[2] = VN_COLD_GUESS; n_seq = 3;
  }
  {
    int first_rti = seq[0] == VN_F_rti;
    const char* r = check_guess(c, x0, d, w0, !first_rti, refused, sizeof refused);
    if (r != NULL) {
      snprintf(reason, VN_REASON_LEN, "%s:%s", first_rti ? "sqp" : VN_RESCUE_NAME, r);
      return NULL;
    }
    for (s = 0; s < n_seq; ++s) {
      if (seq[s] == VN_F_rti) {
        int n = 1;
        o = &c->out[cur];
        if (split) call_feedback(c, x0, d, o);
        else call_ocp(c, VN_F_rti, x0, d, w0, lx, lg, o);
        ok = judge(o, 1, &why);
        if (!strcmp(why, "exception")) {     /* without the multipliers: the cost's Hessian */
          call_ocp(c, VN_F_rti, x0, d, w0, NULL, NULL, o);
          ok = judge(o, 1, &why);
          n = 2;
        }
        while (!strcmp(why, "violation") && n < VN_RTI_ITERATIONS) {
          vn_out* nxt = &c->out[1 - cur];
          call_ocp(c, VN_F_rti, x0, d, o->w, o->lam_x, o->lam_g, nxt);
          cur = 1 - cur; o = nxt;
          ok = judge(o, 1, &why);
          ++n;
        }
        /* the last iterate just above the threshold: applied instead of the rescue, not
         * twice in a row */
        if (!strcmp(why, "violation") && o->viol <= VN_RTI_LAST_VIOLATION && !c->inexact) {
          ok = 1; why = "real_time_last";
        }
        *iterations = n;
      } else {
        int refused_now = 0;
        o = NULL;
        if (seq[s] == VN_COLD_GUESS) {     /* the shifted guess is not needed any more */
          initial_guess(x0, w0);
          lx = lg = NULL;
        }
        if (first_rti) {
          const char* r2 = check_guess(c, x0, d, w0, 1, refused, sizeof refused);
          if (r2 != NULL) { ok = 0; why = r2; refused_now = 1; }
        }
        if (!refused_now) {
          o = &c->out[1 - cur];
          call_ocp(c, VN_F_rescue, x0, d, w0, lx, lg, o);
          ok = judge(o, 0, &why);
          *rescued = ok;
        }
      }
      if (ok) break;
    }
  }
  if (ok) {
    snprintf(reason, VN_REASON_LEN, "%s", why);
    return o;
  }
  snprintf(reason, VN_REASON_LEN, "%s:%s", seq[s < n_seq ? s : n_seq - 1] == VN_F_rti ? "sqp"
           : VN_RESCUE_NAME, why);
  return NULL;
}

/* --- commands (NMPC._safe_command, _fallback_command, _enforce_bounds) ------------------ */
static void idle_command(const vn_controller* c, double* u) {
  int i;
  for (i = 0; i < 3; ++i) {
    u[i] = VN_U_LOWER[i];
    u[3 + i] = c->has_x_last ? c->x_last[9 + i] : 0.0;
  }
}

static int has_plan_now(const vn_controller* c) { return c->has_plan && c->age < VN_N; }

static void fallback_command(const vn_controller* c, double* u) {
  if (has_plan_now(c)) memcpy(u, c->plan + c->age * VN_NU, sizeof(double) * VN_NU);
  else idle_command(c, u);
}

static double clip(double v, double lo, double hi) {     /* np.clip: min(max(v, lo), hi) */
  double a = v < lo ? lo : v;
  return a > hi ? hi : a;
}

static int enforce_bounds(const vn_controller* c, double* u) {
  double safe[VN_NU], v[VN_NU];
  int i, clipped = 0;
  idle_command(c, safe);
  for (i = 0; i < VN_NU; ++i) if (!isfinite(u[i])) { u[i] = safe[i]; clipped = 1; }
  for (i = 0; i < 3; ++i) {
    v[i] = clip(u[i], VN_U_LOWER[i], VN_U_UPPER[i]);
    v[3 + i] = clip(u[3 + i], safe[3 + i] - VN_DPHI_MAX, safe[3 + i] + VN_DPHI_MAX);
  }
  for (i = 0; i < VN_NU; ++i) {
    double tol = 1e-9 * (fabs(u[i]) > 1.0 ? fabs(u[i]) : 1.0);
    if (fabs(v[i] - u[i]) > tol) clipped = 1;
    u[i] = v[i];
  }
  return clipped;
}

/* --- the command guard (ocp.guard.GuardedController) ------------------------------------ */
static const char* ENTRY_NAMES[6] = {"eta", "nu", "eta_dot", "eta_ddot", "J", "phi"};

static void stacked(const vn_measurement* m, double* v) {
  memcpy(v, m->eta, 3 * sizeof(double)); memcpy(v + 3, m->nu, 3 * sizeof(double));
  memcpy(v + 6, m->eta_dot, 3 * sizeof(double)); memcpy(v + 9, m->eta_ddot, 3 * sizeof(double));
  memcpy(v + 12, m->J, 3 * sizeof(double)); memcpy(v + 15, m->phi, 3 * sizeof(double));
}

static void set_limits(vn_controller* c) {
  const vn_config* e = &c->cfg;
  double hi[18] = {INFINITY, INFINITY, e->angle_max, e->speed_max, e->speed_max, e->yaw_rate_max,
                   e->speed_max, e->speed_max, e->yaw_rate_max, e->acceleration_max,
                   e->acceleration_max, e->yaw_acceleration_max, (1.0 + e->thrust_margin) * VN_J_MAX,
                   (1.0 + e->thrust_margin) * VN_J_MAX, (1.0 + e->thrust_margin) * VN_J_MAX,
                   e->angle_max, e->angle_max, e->angle_max};
  int i;
  for (i = 0; i < 18; ++i) {
    c->env_hi[i] = hi[i];
    c->env_lo[i] = (i >= 12 && i < 15) ? 0.0 : -hi[i];
  }
}

static void float_repr(double v, char* buf, size_t n) {      /* Python's repr of a non-finite */
  snprintf(buf, n, "%s", isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf"));
}

/* check_measurement: 0 when usable, else the status and the reason */
static int guard_check(const vn_controller* c, const vn_measurement* m, char* reason) {
  double v[18], dist;
  int i;
  char num[16];
  stacked(m, v);
  if (!isfinite(m->t)) {
    float_repr(m->t, num, sizeof num);
    snprintf(reason, VN_REASON_LEN, "t=%s is not finite", num);
    return VN_NONFINITE_MEASUREMENT;
  }
  for (i = 0; i < 18; ++i)
    if (!isfinite(v[i])) {
      float_repr(v[i], num, sizeof num);
      snprintf(reason, VN_REASON_LEN, "%s[%d]=%s is not finite", ENTRY_NAMES[i / 3], i % 3, num);
      return VN_NONFINITE_MEASUREMENT;
    }
  for (i = 0; i < 18; ++i)
    if (v[i] < c->env_lo[i] || v[i] > c->env_hi[i]) {
      snprintf(reason, VN_REASON_LEN, "%s[%d]=%.6g is outside the plausible [%.6g, %.6g]",
               ENTRY_NAMES[i / 3], i % 3, v[i], c->env_lo[i], c->env_hi[i]);
      return VN_IMPLAUSIBLE_MEASUREMENT;
    }
  dist = hypot(m->eta[0] - c->cfg.eta_ref[0], m->eta[1] - c->cfg.eta_ref[1]);
  if (!(dist <= c->cfg.position_radius)) {
    snprintf(reason, VN_REASON_LEN, "eta[0:2]=(%.6g, %.6g) m is %.6g m from the target, beyond "
             "the plausible %g m", m->eta[0], m->eta[1], dist, c->cfg.position_radius);
    return VN_IMPLAUSIBLE_MEASUREMENT;
  }
  return VN_OK;
}

static void guard_bound(double* u) {                         /* GuardedController.bound */
  int i;
  for (i = 0; i < 3; ++i) {
    u[i] = clip(u[i], VN_J_MIN, VN_J_MAX);
    if (fabs(u[3 + i]) > VN_ANGLE_WRAP_RAD) u[3 + i] = wrap_to_pi(u[3 + i]);
  }
}

/* NMPC.safe_command: the step of a measurement the guard rejected */
static void safe_command(vn_controller* c, const vn_measurement* m, double* u) {
  int i, ok = 1;
  time_update(c);
  c->age += VN_SHIFT;
  c->failures += 1;
  for (i = 0; i < 3; ++i) if (!isfinite(m->phi[i]) || fabs(m->phi[i]) > VN_STATE_RANGE) ok = 0;
  if (ok) {
    double last[VN_NX];
    if (c->has_x_last) memcpy(last, c->x_last, sizeof last);
    else memset(last, 0, sizeof last);
    memcpy(c->x_last, last, sizeof last);
    for (i = 0; i < 3; ++i) c->x_last[9 + i] = last[9 + i] + wrap_to_pi(m->phi[i] - last[9 + i]);
    c->has_x_last = 1;
  }
  fallback_command(c, u);
  enforce_bounds(c, u);
  if (VN_HAS_OBSERVER) ekf_time_update(c, u);
}

/* --- the interface ------------------------------------------------------------------------ */
int vn_feedback(vn_controller* c, const vn_measurement* m, vn_command* cmd) {
  double t0 = now_s(), y[VN_NX], x0[VN_NX], d[VN_ND], u[VN_NU], prep_time = 0.0, t_own;
  int status, i;
  vn_out* o;
  memset(cmd, 0, sizeof *cmd);
  cmd->cost = cmd->max_violation = NAN;
  status = guard_check(c, m, cmd->reason);
  if (status != VN_OK) {
    safe_command(c, m, u);
    guard_bound(u);
    memcpy(cmd->u, u, sizeof u);
    cmd->status = status;
    cmd->feedback_time_s = now_s() - t0;
    c->fail_solvers = 0;
    return status;
  }
  /* _take_prepared */
  if (!c->prep.valid || c->prep.age != c->age || c->prep.sol != c->sol) {
    double tp = now_s();
    vn_prepare(c);
    t0 += now_s() - tp;          /* the feedback's own time leaves its preparation out */
  }
  prep_time = c->prep.time_s;
  c->prep.valid = 0;
  c->age += VN_SHIFT;
  memcpy(y, m->eta, 3 * sizeof(double)); memcpy(y + 3, m->nu, 3 * sizeof(double));
  memcpy(y + 6, m->J, 3 * sizeof(double)); memcpy(y + 9, m->phi, 3 * sizeof(double));
  if (c->has_x_last) {                                   /* unwrap_like(y, x_last) */
    static const int angles[4] = {2, 9, 10, 11};
    for (i = 0; i < 4; ++i) {
      int k = angles[i];
      y[k] = c->x_last[k] + wrap_to_pi(y[k] - c->x_last[k]);
    }
  }
  memcpy(c->x_last, y, sizeof y);
  c->has_x_last = 1;
  if (VN_HAS_OBSERVER) {
    ekf_measurement_update(c, y);
    disturbance(c, d);
    memcpy(x0, VN_USE_ESTIMATED_STATE ? c->z : y, sizeof x0);
  } else {
    memset(d, 0, sizeof d);
    memcpy(x0, y, sizeof x0);
  }
  o = solve(c, x0, d, cmd->reason, &cmd->iterations, &cmd->rescued);
  c->inexact = o != NULL && !strcmp(cmd->reason, "real_time_last");
  if (o != NULL) {
    memcpy(c->last_d, d, sizeof d);
    memcpy(c->last_J, o->J, sizeof(double) * VN_NJ);
    c->has_last_target = 1;
    memcpy(c->w, o->w, sizeof c->w);                     /* _accept */
    memcpy(c->lam_x, o->lam_x, sizeof c->lam_x);
    memcpy(c->lam_g, o->lam_g, sizeof c->lam_g);
    c->has_warm = 1;
    c->sol = ++c->sol_counter;
    memcpy(c->plan, o->u_plan, sizeof c->plan);          /* u_plan (6 x N) column k = row k */
    c->has_plan = 1;
    c->age = 0;
    memcpy(u, o->u_plan, sizeof u);
    c->failures = 0;
    status = VN_OK;
    cmd->cost = o->cost;
    cmd->max_violation = o->viol;
  } else {
    status = has_plan_now(c) ? VN_FALLBACK : VN_SOLVER_FAILED;
    fallback_command(c, u);
    c->failures += 1;
  }
  cmd->clipped = enforce_bounds(c, u);
  memcpy(c->applied, u, sizeof u);
  c->has_applied = 1;
  guard_bound(u);
  memcpy(cmd->u, u, sizeof u);
  cmd->status = status;
  t_own = now_s() - t0;
  cmd->prepare_time_s = prep_time;
  cmd->feedback_time_s = t_own;
  c->fail_solvers = 0;
  return status;
}

int vn_reset(vn_controller* c, double t0, const vn_measurement* m) {
  char reason[VN_REASON_LEN];
  double x[VN_NX];
  (void) t0;
  if (m != NULL && guard_check(c, m, reason) != VN_OK) m = NULL;
  c->has_warm = 0; c->sol = 0; c->has_plan = 0; c->age = 0; c->failures = 0;
  c->inexact = 0;
  c->has_x_last = 0; c->prep.valid = 0; c->has_applied = 0; c->has_last_target = 0;
  if (m != NULL) {
    memcpy(x, m->eta, 3 * sizeof(double)); memcpy(x + 3, m->nu, 3 * sizeof(double));
    memcpy(x + 6, m->J, 3 * sizeof(double)); memcpy(x + 9, m->phi, 3 * sizeof(double));
    memcpy(c->x_last, x, sizeof x);
    c->has_x_last = 1;
  }
  ekf_reset(c, c->has_x_last ? c->x_last : NULL);
  return 0;
}

void vn_config_default(vn_config* cfg) {
  memset(cfg, 0, sizeof *cfg);
  cfg->position_radius = VN_ENV_POSITION_RADIUS;
  cfg->speed_max = VN_ENV_SPEED_MAX;
  cfg->yaw_rate_max = VN_ENV_YAW_RATE_MAX;
  cfg->acceleration_max = VN_ENV_ACCELERATION_MAX;
  cfg->yaw_acceleration_max = VN_ENV_YAW_ACCELERATION_MAX;
  cfg->angle_max = VN_ENV_ANGLE_MAX;
  cfg->thrust_margin = VN_ENV_THRUST_MARGIN;
}

static void* tracked(vn_controller* c, size_t n) {
  c->allocated += (long) n;
  return calloc(n ? n : 1, 1);
}

/* One solve of the rescue solver from rest at the target: its library (fatrop) creates its
 * solver object on the first solve, so that happens here and no step allocates. Its result
 * is dropped; vn_reset follows. */
static void warm_up(vn_controller* c) {
  double x0[VN_NX], d[VN_ND] = {0.0, 0.0, 0.0};
  memset(x0, 0, sizeof x0);
  x0[0] = c->cfg.eta_ref[0]; x0[1] = c->cfg.eta_ref[1]; x0[2] = c->cfg.eta_ref[2];
  x0[6] = x0[7] = x0[8] = VN_J_MIN;
  initial_guess(x0, c->w0);
  call_ocp(c, VN_F_rescue, x0, d, c->w0, NULL, NULL, &c->out[0]);
}

#define VN_BIND(tag, sym) \
  c->fn[VN_F_##tag].eval = sym; c->fn[VN_F_##tag].work = sym##_work; \
  c->fn[VN_F_##tag].checkout = sym##_checkout; c->fn[VN_F_##tag].release = sym##_release; \
  c->fn[VN_F_##tag].incref = sym##_incref; c->fn[VN_F_##tag].decref = sym##_decref;

vn_controller* vn_create(const vn_config* cfg) {
  vn_controller* c;
  unsigned char* pool;
  int k;
  if (cfg == NULL || !(cfg->position_radius > 0) || !(cfg->speed_max > 0) || !(cfg->yaw_rate_max > 0)
      || !(cfg->acceleration_max > 0) || !(cfg->yaw_acceleration_max > 0) || !(cfg->angle_max > 0)
      || !(cfg->thrust_margin > 0) || !all_finite(cfg->eta_ref, 3)) return NULL;
  c = (vn_controller*) calloc(1, sizeof *c);
  if (c == NULL) return NULL;
  c->allocated = (long) sizeof *c;
  c->cfg = *cfg;
  VN_FUNCTIONS(VN_BIND)
  for (k = 0; k < VN_NFN; ++k) {
    vn_fn* f = &c->fn[k];
    casadi_int sz_arg = 0, sz_res = 0, sz_iw = 0, sz_w = 0;
    f->incref();
    f->work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    f->arg = (const casadi_real**) tracked(c, sizeof(casadi_real*) * (size_t) sz_arg);
    f->res = (casadi_real**) tracked(c, sizeof(casadi_real*) * (size_t) sz_res);
    f->iw = (casadi_int*) tracked(c, sizeof(casadi_int) * (size_t) sz_iw);
    f->w = (casadi_real*) tracked(c, sizeof(casadi_real) * (size_t) sz_w);
    f->mem = f->checkout();
    if (!f->arg || !f->res || !f->iw || !f->w || f->mem < 0) { vn_free(c); return NULL; }
  }
  pool = (unsigned char*) tracked(c, VN_POOL_BYTES);
  if (pool == NULL) { vn_free(c); return NULL; }
  vn_pool_init(&c->pool, pool, VN_POOL_BYTES);
  set_limits(c);
  warm_up(c);
  vn_reset(c, 0.0, NULL);
  return c;
}

void vn_free(vn_controller* c) {
  int k;
  if (c == NULL) return;
  for (k = 0; k < VN_NFN; ++k) {
    vn_fn* f = &c->fn[k];
    if (f->eval == NULL) continue;
    if (f->arg != NULL && f->mem >= 0) f->release(f->mem);
    if (f->decref) f->decref();
    free((void*) f->arg); free(f->res); free(f->iw); free(f->w);
  }
  free(c->pool.base);
  free(c);
}

const char* vn_status_name(int s) {
  switch (s) {
    case VN_OK: return "ok";
    case VN_FALLBACK: return "fallback";
    case VN_SOLVER_FAILED: return "solver_failed";
    case VN_NONFINITE_MEASUREMENT: return "nonfinite_measurement";
    case VN_IMPLAUSIBLE_MEASUREMENT: return "implausible_measurement";
    default: return "unknown";
  }
}

long vn_allocated_bytes(const vn_controller* c) { return c->allocated; }
long vn_heap_fallbacks(const vn_controller* c) { return c->pool.fallbacks; }

#ifdef VN_TEST_HOOKS
void vn_test_fail_solvers(vn_controller* c, int on) { c->fail_solvers = on != 0; }
#endif
