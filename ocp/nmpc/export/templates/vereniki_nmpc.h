/* Vereniki DP: the constrained NMPC (real-time iteration) as a C library.
 *
 * One controller object holds everything between two control steps: the last accepted
 * plan and its multipliers, the disturbance EKF's estimate and covariance, the preparation
 * of the next step. Every buffer is allocated by vn_create; the steps allocate nothing
 * (see README.md, "Memory").
 *
 * A control period (1 s):
 *
 *     vn_feedback(c, &measurement, &command);   apply command.u to the jets
 *     vn_prepare(c);                             before the next measurement arrives
 *
 * vn_feedback prepares by itself when no preparation is at hand (the first step, or after
 * vn_reset), so calling vn_prepare is optional; it moves work off the measurement's path.
 *
 * Units SI, angles in radians. Frames: inertial {I} (pose x, y, psi) and body {B} (u surge,
 * v sway, r yaw rate), as in the Python test bench. Jets A, B, C in that order.
 */
#ifndef VERENIKI_NMPC_H
#define VERENIKI_NMPC_H

#ifdef __cplusplus
extern "C" {
#endif

/* Status of a step: the vocabulary of the Python controllers (ocp.interface.Status). */
typedef enum {
  VN_OK = 0,                      /* the NMPC produced the command */
  VN_FALLBACK = 1,                /* a solver failed or was not accepted: the shifted last plan */
  VN_SOLVER_FAILED = 2,           /* a solver failed, no plan: jets idle at J_min, present angles */
  VN_NONFINITE_MEASUREMENT = 3,   /* a measured entry was NaN or infinite; it never reached the law */
  VN_IMPLAUSIBLE_MEASUREMENT = 4  /* a finite measurement outside the plausibility envelope */
} vn_status;

#define VN_REASON_LEN 256

/* What vn_create needs at run time; everything else is fixed by the export. */
typedef struct {
  double eta_ref[3];              /* target pose [x m, y m, psi rad] in {I} */
  /* the plausibility envelope (ocp.guard.PlausibilityEnvelope) */
  double position_radius;         /* largest distance of (x, y) from the target [m] */
  double speed_max;               /* largest |u|, |v|, |x_dot|, |y_dot| [m/s] */
  double yaw_rate_max;            /* largest |r|, |psi_dot| [rad/s] */
  double acceleration_max;        /* largest |x_ddot|, |y_ddot| [m/s^2] */
  double yaw_acceleration_max;    /* largest |psi_ddot| [rad/s^2] */
  double angle_max;               /* largest |psi|, |phi_i| [rad] */
  double thrust_margin;           /* measured thrust in [0, (1 + margin) J_max] [-] */
} vn_config;

/* One measurement, the entries of ocp.interface.Measurement in its order. */
typedef struct {
  double t;                       /* time [s] */
  double eta[3];                  /* [x, y, psi] in {I} [m, m, rad] */
  double nu[3];                   /* [u, v, r] in {B} [m/s, m/s, rad/s] */
  double eta_dot[3];              /* inertial velocity [m/s, m/s, rad/s] */
  double eta_ddot[3];             /* inertial acceleration [m/s^2, m/s^2, rad/s^2] */
  double J[3];                    /* jet thrusts as reported [N] */
  double phi[3];                  /* jet angles as reported [rad] */
} vn_measurement;

/* One step's answer. */
typedef struct {
  double u[6];                    /* [Jdes_A, Jdes_B, Jdes_C] [N], [phides_A..C] [rad] */
  vn_status status;
  char reason[VN_REASON_LEN];     /* why (solver:outcome, or the bad entry) */
  double prepare_time_s;          /* wall time of the preparation this step used [s] */
  double feedback_time_s;         /* wall time of vn_feedback, its own preparation excluded [s] */
  double cost;                    /* the accepted plan's cost (NaN without one) */
  double max_violation;           /* its largest constraint violation [scaled units] */
  int iterations;                 /* SQP steps of the real-time iteration (0: none ran) */
  int rescued;                    /* 1 when the converged rescue solver produced the plan */
  int clipped;                    /* 1 when the command was moved into its bounds */
} vn_command;

typedef struct vn_controller vn_controller;

/* The default envelope and a zero target. */
void vn_config_default(vn_config* config);
/* A controller (NULL when out of memory or the config is invalid). Allocates everything. */
vn_controller* vn_create(const vn_config* config);
/* Forget the plan and restart the estimate at the measurement (NULL: at the origin);
 * a measurement the envelope rejects counts as NULL. t0 is unused (the interface's). */
int vn_reset(vn_controller* c, double t0, const vn_measurement* m);
/* The next step's work that needs no measurement (the EKF's time update with the last
 * command, the shifted plan, its QP). Returns 0. */
int vn_prepare(vn_controller* c);
/* One step: the command for measurement m. Returns the status (also in cmd->status). */
int vn_feedback(vn_controller* c, const vn_measurement* m, vn_command* cmd);
void vn_free(vn_controller* c);
/* "ok", "fallback", "solver_failed", "nonfinite_measurement", "implausible_measurement". */
const char* vn_status_name(int status);
/* Bytes the controller allocated in vn_create, and the heap allocations its solvers asked
 * for after vn_create that its own pool could not serve (0 is the design). */
long vn_allocated_bytes(const vn_controller* c);
long vn_heap_fallbacks(const vn_controller* c);

#ifdef VN_TEST_HOOKS
/* Tests only: with on != 0 every solver call of the next vn_feedback fails, as a QP that
 * hpipm does not solve does. */
void vn_test_fail_solvers(vn_controller* c, int on);
#endif

#ifdef __cplusplus
}
#endif
#endif
