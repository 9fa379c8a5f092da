/* Replay measurements through the exported NMPC.
 *
 *   replay MEASUREMENTS.csv COMMANDS.csv
 *
 * MEASUREMENTS.csv: a header line, then one row per line:
 *   kind,t,eta0,eta1,eta2,nu0,nu1,nu2,eta_dot0..2,eta_ddot0..2,J0,J1,J2,phi0,phi1,phi2[,fail]
 * kind is "reset" (vn_reset with this measurement) or "step" (vn_prepare, except before the
 * first step after a reset, then vn_feedback); fail=1 (tests, VN_TEST_HOOKS) makes every
 * solver call of that step fail. NaN and inf are read as such.
 * COMMANDS.csv: k,t,u0..u5,status,prepare_s,feedback_s,iterations,rescued,reason
 * (commands with 17 significant digits: they read back to the same doubles).
 * On stdout: the p50, p99 and max of vn_prepare and vn_feedback and of the whole step [ms],
 * and the peak resident memory (VmHWM on Linux, else getrusage), also right after vn_create. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE      /* RTLD_DEFAULT */
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/resource.h>
#if defined(__linux__) || defined(__APPLE__)
#include <dlfcn.h>
#endif
#include "vereniki_nmpc.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double) ts.tv_sec + 1e-9 * (double) ts.tv_nsec;
}

/* peak resident memory [kB]: the process's own high-water mark (Linux: VmHWM, which exec
 * resets, unlike getrusage's maximum, which a child keeps from its parent), else getrusage */
static long peak_kB(void) {
  struct rusage ru;
  FILE* f = fopen("/proc/self/status", "r");
  if (f != NULL) {
    char buf[256];
    long v = -1;
    while (fgets(buf, sizeof buf, f) != NULL)
      if (sscanf(buf, "VmHWM: %ld", &v) == 1) break;
    fclose(f);
    if (v >= 0) return v;
  }
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*) a, y = *(const double*) b;
  return (x > y) - (x < y);
}

static double quantile(double* v, int n, double q) {      /* numpy's linear interpolation */
  double pos, frac;
  int i;
  if (n == 0) return 0.0;
  qsort(v, (size_t) n, sizeof(double), cmp);
  pos = q * (n - 1);
  i = (int) pos;
  frac = pos - i;
  return i + 1 < n ? v[i] + frac * (v[i + 1] - v[i]) : v[i];
}

int main(int argc, char** argv) {
  FILE *in, *out;
  char line[8192];
  vn_config cfg;
  vn_controller* c;
  double *tp, *tf, *ts;
  int n = 0, cap = 1024, k = 0, fresh = 1;
  long (*count)(int) = NULL;
  long rss_created;
  if (argc < 3) {
    fprintf(stderr, "usage: %s MEASUREMENTS.csv COMMANDS.csv [eta_ref_x eta_ref_y eta_ref_psi]\n", argv[0]);
    return 2;
  }
  in = fopen(argv[1], "r");
  out = fopen(argv[2], "w");
  if (in == NULL || out == NULL) { fprintf(stderr, "replay: cannot open the files\n"); return 2; }
  vn_config_default(&cfg);
  if (argc >= 6) {
    cfg.eta_ref[0] = atof(argv[3]); cfg.eta_ref[1] = atof(argv[4]); cfg.eta_ref[2] = atof(argv[5]);
  }
  c = vn_create(&cfg);
  if (c == NULL) { fprintf(stderr, "replay: vn_create failed\n"); return 1; }
  rss_created = peak_kB();
#if defined(__linux__) || defined(__APPLE__)
  /* a test's allocation counter (LD_PRELOAD), where one is loaded: it counts the heap
   * requests made between count(1) and count(0), i.e. inside vn_prepare and vn_feedback */
  count = (long (*)(int)) dlsym(RTLD_DEFAULT, "vn_test_count_allocations");
#endif
  tp = malloc(sizeof(double) * cap); tf = malloc(sizeof(double) * cap); ts = malloc(sizeof(double) * cap);
  fprintf(out, "k,t,u0,u1,u2,u3,u4,u5,status,prepare_s,feedback_s,iterations,rescued,reason\n");
  if (fgets(line, sizeof line, in) == NULL) { fprintf(stderr, "replay: empty input\n"); return 2; }
  while (fgets(line, sizeof line, in) != NULL) {
    vn_measurement m;
    vn_command cmd;
    double v[20];
    char kind[16];
    char* p = line;
    int i, fail = 0, nv = 0;
    double t0, t1, t2;
    if (sscanf(p, "%15[^,]", kind) != 1) continue;
    p = strchr(p, ',');
    while (p != NULL && nv < 20) {
      v[nv++] = strtod(p + 1, NULL);
      p = strchr(p + 1, ',');
    }
    if (nv < 19) { fprintf(stderr, "replay: a row has %d numbers, 19 needed\n", nv); return 2; }
    if (nv >= 20) fail = v[19] != 0.0;
    m.t = v[0];
    for (i = 0; i < 3; ++i) {
      m.eta[i] = v[1 + i]; m.nu[i] = v[4 + i]; m.eta_dot[i] = v[7 + i];
      m.eta_ddot[i] = v[10 + i]; m.J[i] = v[13 + i]; m.phi[i] = v[16 + i];
    }
    if (!strcmp(kind, "reset")) { vn_reset(c, m.t, &m); fresh = 1; continue; }
#ifdef VN_TEST_HOOKS
    vn_test_fail_solvers(c, fail);
#else
    (void) fail;
#endif
    if (count != NULL) count(1);
    t0 = now_s();
    if (!fresh) vn_prepare(c);
    t1 = now_s();
    vn_feedback(c, &m, &cmd);
    t2 = now_s();
    if (count != NULL) count(0);
    fresh = 0;
    if (n == cap) {
      cap *= 2;
      tp = realloc(tp, sizeof(double) * cap); tf = realloc(tf, sizeof(double) * cap);
      ts = realloc(ts, sizeof(double) * cap);
    }
    tp[n] = t1 - t0; tf[n] = t2 - t1; ts[n] = t2 - t0; ++n;
    fprintf(out, "%d,%.17g", k++, m.t);
    for (i = 0; i < 6; ++i) fprintf(out, ",%.17g", cmd.u[i]);
    fprintf(out, ",%s,%.9g,%.9g,%d,%d,\"%s\"\n", vn_status_name(cmd.status), cmd.prepare_time_s,
            cmd.feedback_time_s, cmd.iterations, cmd.rescued, cmd.reason);
  }
  if (count != NULL) printf("allocations in vn_prepare and vn_feedback: %ld\n", count(0));
  printf("heap fallbacks of the solvers' pool: %ld\n", vn_heap_fallbacks(c));
  printf("controller memory allocated by vn_create: %ld bytes\n", vn_allocated_bytes(c));
  vn_free(c);
  fclose(in);
  fclose(out);
  printf("steps: %d\n", n);
  printf("vn_prepare  [ms]: p50 %.4f p99 %.4f max %.4f\n", 1e3 * quantile(tp, n, 0.5),
         1e3 * quantile(tp, n, 0.99), 1e3 * quantile(tp, n, 1.0));
  printf("vn_feedback [ms]: p50 %.4f p99 %.4f max %.4f\n", 1e3 * quantile(tf, n, 0.5),
         1e3 * quantile(tf, n, 0.99), 1e3 * quantile(tf, n, 1.0));
  printf("step        [ms]: p50 %.4f p99 %.4f max %.4f\n", 1e3 * quantile(ts, n, 0.5),
         1e3 * quantile(ts, n, 0.99), 1e3 * quantile(ts, n, 1.0));
  printf("peak memory [kB]: %ld\n", peak_kB());
  printf("peak memory after vn_create [kB]: %ld\n", rss_created);
  free(tp); free(tf); free(ts);
  return 0;
}
