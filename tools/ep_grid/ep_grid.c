/*
 * ep_grid: an independent reference solver for the monodomain Mitchell-Schaeffer model on a
 * box, by finite differences on a regular vertex grid. It shares no code with the SPH
 * plug-in, only the equations (MODEL.md section 3) and the parameter names.
 *
 *   dv/dt = d_x v_xx + d_y v_yy + d_z v_zz + w v^2 (1 - v)/tau_in - v/tau_out + J
 *   dw/dt = (1 - w)/tau_open if v < v_gate, else -w/tau_close
 *
 * Fibres lie along x: d_x = d_f, d_y = d_z = ar d_f. Nodes sit at i dx, i = 0..N, faces
 * included; the no-flux boundary is the mirror node v_{-1} = v_{1} (second order). Time
 * stepping is forward Euler at cfl times the diffusion limit dx^2 / (2 (d_x + d_y + d_z)),
 * capped by --dt-max. The activation time of a node is the first upward crossing of
 * v_threshold, interpolated linearly inside the step.
 *
 * Output: a NumPy .npy file of float64 activation times (s), shape (nx, ny, nz) in C order,
 * -1 where a node never activated; the grid spacing and the run's figures go to stdout as
 * one JSON object.
 *
 * Usage: ep_grid --out FILE [--size LX LY LZ] [--dx H] [--end T] [--stim-min X Y Z]
 *                [--stim-max X Y Z] [--d_f D] [--ar A] [--tau_in ..] [--tau_out ..]
 *                [--tau_open ..] [--tau_close ..] [--v_gate ..] [--v_threshold ..]
 *                [--amplitude J] [--duration T] [--cfl C] [--dt-max T] [--threads N]
 * All values in SI (m, s, m^2/s, 1/s).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct opts {
  const char *out;
  double size[3], dx, end;
  double stim_lo[3], stim_hi[3];
  double d_f, ar, tau_in, tau_out, tau_open, tau_close, v_gate, v_threshold;
  double amplitude, duration, cfl, dt_max;
  int threads;
} opts;

static void usage(void) {
  fprintf(stderr, "usage: ep_grid --out FILE [--size LX LY LZ] [--dx H] [--end T] "
                  "[--stim-min X Y Z] [--stim-max X Y Z] [--d_f D] [--ar A] [--tau_in T] "
                  "[--tau_out T] [--tau_open T] [--tau_close T] [--v_gate V] "
                  "[--v_threshold V] [--amplitude J] [--duration T] [--cfl C] [--dt-max T] "
                  "[--threads N]   (SI units)\n");
  exit(1);
}

static double num(const char *s) {
  char *end;
  double v = strtod(s, &end);
  if (end == s || *end != '\0') {
    fprintf(stderr, "ep_grid: '%s' is not a number\n", s);
    exit(1);
  }
  return v;
}

static void parse(int argc, char **argv, opts *o) {
  *o = (opts){.size = {20e-3, 7e-3, 3e-3},
              .dx = 0.2e-3,
              .end = 0.1,
              .stim_hi = {1.5e-3, 1.5e-3, 1.5e-3},
              .d_f = 3e-4,
              .ar = 0.16,
              .tau_in = 0.3e-3,
              .tau_out = 6e-3,
              .tau_open = 120e-3,
              .tau_close = 150e-3,
              .v_gate = 0.13,
              .v_threshold = 0.5,
              .amplitude = 5e3,
              .duration = 2e-3,
              .cfl = 0.5,
              .dt_max = 1e-4,
              .threads = 0};
  struct {
    const char *name;
    double *dst;
    int n;
  } table[] = {
      {"--size", o->size, 3},
      {"--dx", &o->dx, 1},
      {"--end", &o->end, 1},
      {"--stim-min", o->stim_lo, 3},
      {"--stim-max", o->stim_hi, 3},
      {"--d_f", &o->d_f, 1},
      {"--ar", &o->ar, 1},
      {"--tau_in", &o->tau_in, 1},
      {"--tau_out", &o->tau_out, 1},
      {"--tau_open", &o->tau_open, 1},
      {"--tau_close", &o->tau_close, 1},
      {"--v_gate", &o->v_gate, 1},
      {"--v_threshold", &o->v_threshold, 1},
      {"--amplitude", &o->amplitude, 1},
      {"--duration", &o->duration, 1},
      {"--cfl", &o->cfl, 1},
      {"--dt-max", &o->dt_max, 1},
  };
  for (int a = 1; a < argc; a++) {
    if (strcmp(argv[a], "--out") == 0 && a + 1 < argc) {
      o->out = argv[++a];
      continue;
    }
    if (strcmp(argv[a], "--threads") == 0 && a + 1 < argc) {
      o->threads = (int)num(argv[++a]);
      continue;
    }
    size_t k = 0, nt = sizeof table / sizeof table[0];
    while (k < nt && strcmp(argv[a], table[k].name) != 0) k++;
    if (k == nt || a + table[k].n >= argc) usage();
    for (int q = 0; q < table[k].n; q++) table[k].dst[q] = num(argv[++a]);
  }
  if (o->out == NULL || !(o->dx > 0) || !(o->end > 0) || !(o->cfl > 0 && o->cfl <= 1)) usage();
}

/* Writes a float64 C-order array as NumPy .npy (format 1.0). */
static int write_npy(const char *path, const double *a, const int dims[3]) {
  FILE *f = fopen(path, "wb");
  if (f == NULL) return -1;
  char header[128];
  int len = snprintf(header, sizeof header,
                     "{'descr': '<f8', 'fortran_order': False, 'shape': (%d, %d, %d), }", dims[0],
                     dims[1], dims[2]);
  int total = 10 + len + 1;
  int pad = (64 - total % 64) % 64;
  unsigned short hlen = (unsigned short)(len + pad + 1);
  fwrite("\x93NUMPY\x01\x00", 1, 8, f);
  unsigned char hl[2] = {(unsigned char)(hlen & 0xff), (unsigned char)(hlen >> 8)};
  fwrite(hl, 1, 2, f);
  fwrite(header, 1, (size_t)len, f);
  for (int k = 0; k < pad; k++) fputc(' ', f);
  fputc('\n', f);
  size_t n = (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2];
  size_t wrote = fwrite(a, sizeof *a, n, f);
  return fclose(f) == 0 && wrote == n ? 0 : -1;
}

static double wall(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
  opts o;
  parse(argc, argv, &o);
  if (o.threads > 0) omp_set_num_threads(o.threads);
  int nn[3];
  double h[3];
  for (int a = 0; a < 3; a++) {
    int cells = (int)lround(o.size[a] / o.dx);
    if (cells < 1) cells = 1;
    nn[a] = cells + 1;
    h[a] = o.size[a] / cells;
  }
  const int nx = nn[0], ny = nn[1], nz = nn[2];
  size_t n = (size_t)nx * ny * nz;
  double *v = calloc(n, sizeof *v), *vn = calloc(n, sizeof *vn), *w = malloc(n * sizeof *w);
  double *t_act = malloc(n * sizeof *t_act);
  unsigned char *stim = calloc(n, 1);
  if (!v || !vn || !w || !t_act || !stim) {
    fprintf(stderr, "ep_grid: out of memory for %zu nodes\n", n);
    return 2;
  }
  size_t n_stim = 0;
  for (int i = 0; i < nx; i++)
    for (int j = 0; j < ny; j++)
      for (int k = 0; k < nz; k++) {
        size_t q = ((size_t)i * ny + j) * nz + k;
        double x[3] = {i * h[0], j * h[1], k * h[2]};
        int in = 1;
        for (int a = 0; a < 3; a++)
          in &= x[a] >= o.stim_lo[a] - 1e-12 && x[a] <= o.stim_hi[a] + 1e-12;
        stim[q] = (unsigned char)in;
        n_stim += (size_t)in;
        w[q] = 1;
        t_act[q] = -1;
      }
  if (n_stim == 0) {
    fprintf(stderr, "ep_grid: the stimulus box holds no node\n");
    return 1;
  }
  double d[3] = {o.d_f, o.ar * o.d_f, o.ar * o.d_f};
  double c[3];
  for (int a = 0; a < 3; a++) c[a] = nn[a] > 1 ? d[a] / (h[a] * h[a]) : 0;
  double dt = o.cfl / (2 * (c[0] + c[1] + c[2]));
  double dt_r = 2.0 / (1.0 / o.tau_in + 1.0 / o.tau_out);
  if (o.cfl * dt_r < dt) dt = o.cfl * dt_r;
  if (dt > o.dt_max) dt = o.dt_max;
  int64_t steps = (int64_t)ceil(o.end / dt - 1e-9);
  dt = o.end / (double)steps;
  double t0 = wall();
  for (int64_t s = 0; s < steps; s++) {
    double t = (double)s * dt;
    double lo = t > 0 ? t : 0, hi = t + dt < o.duration ? t + dt : o.duration;
    double charge = hi > lo ? o.amplitude * (hi - lo) : 0;
#pragma omp parallel for schedule(static)
    for (int i = 0; i < nx; i++) {
      int im = i > 0 ? i - 1 : 1, ip = i < nx - 1 ? i + 1 : nx - 2;
      if (nx == 1) im = ip = 0;
      for (int j = 0; j < ny; j++) {
        int jm = j > 0 ? j - 1 : 1, jp = j < ny - 1 ? j + 1 : ny - 2;
        if (ny == 1) jm = jp = 0;
        for (int k = 0; k < nz; k++) {
          int km = k > 0 ? k - 1 : 1, kp = k < nz - 1 ? k + 1 : nz - 2;
          if (nz == 1) km = kp = 0;
          size_t q = ((size_t)i * ny + j) * nz + k;
          double vq = v[q], wq = w[q];
          double lap =
              c[0] *
                  (v[((size_t)im * ny + j) * nz + k] + v[((size_t)ip * ny + j) * nz + k] - 2 * vq) +
              c[1] *
                  (v[((size_t)i * ny + jm) * nz + k] + v[((size_t)i * ny + jp) * nz + k] - 2 * vq) +
              c[2] * (v[q - k + km] + v[q - k + kp] - 2 * vq);
          double vnew = vq + dt * (lap + wq * vq * vq * (1 - vq) / o.tau_in - vq / o.tau_out);
          if (stim[q]) vnew += charge;
          w[q] = wq + dt * (vq < o.v_gate ? (1 - wq) / o.tau_open : -wq / o.tau_close);
          if (t_act[q] < 0 && vq < o.v_threshold && vnew >= o.v_threshold)
            t_act[q] = t + dt * (o.v_threshold - vq) / (vnew - vq);
          vn[q] = vnew;
        }
      }
    }
    double *tmp = v;
    v = vn;
    vn = tmp;
  }
  double elapsed = wall() - t0;
  size_t never = 0;
  double latest = 0;
  for (size_t q = 0; q < n; q++) {
    if (t_act[q] < 0)
      never++;
    else if (t_act[q] > latest)
      latest = t_act[q];
  }
  if (write_npy(o.out, t_act, nn) != 0) {
    fprintf(stderr, "ep_grid: cannot write %s\n", o.out);
    return 2;
  }
  printf("{\"nodes\": [%d, %d, %d], \"spacing\": [%.17g, %.17g, %.17g], \"dt\": %.17g, "
         "\"steps\": %lld, \"wall_seconds\": %.3f, \"not_activated\": %zu, "
         "\"latest_activation\": %.17g, \"threads\": %d}\n",
         nx, ny, nz, h[0], h[1], h[2], dt, (long long)steps, elapsed, never, latest,
         omp_get_max_threads());
  free(v);
  free(vn);
  free(w);
  free(t_act);
  free(stim);
  return 0;
}
