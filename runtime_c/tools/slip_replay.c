/*
 * slip_replay: run one estimator of the slipest C runtime over a CSV log, as Python's Estimator.run.
 *
 *   slip_replay --model NAME --estimator ekf|ukf|smo|mhe [options] --out OUT.csv IN.csv
 *
 * Input: a header row of column names, then one row per sample: t, u_<input> for every model input,
 * z_<measurement> for every measurement (empty or nan: masked); other columns are ignored (the CSV
 * that slipest compare writes replays as it is). Output: t, every state, status (the warning bits of
 * the step; a negative runtime error code if the step was rejected and the state kept: the next step
 * then predicts over the time since the last accepted row), %.17g.
 * Row 0 initialises the estimator from the first measurement (measured states copied, slips 0).
 * Fields are plain (no quoting); a UTF-8 byte order mark and CRLF line ends are accepted.
 * Malformed input: "file:line:column: message" on stderr, exit 2, no output file. Exit 3 if some
 * step was rejected by the runtime (the output is complete, those rows have a negative status).
 * OUT is written to OUT.tmp and renamed over OUT when complete; OUT must be absent or a regular file
 * (a folder, a link, a device or a pipe is refused, exit 2: the rename would replace it).
 */
#define _POSIX_C_SOURCE 200809L /* lstat, open, fsync, fdopen: the output file checks (POSIX) */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "slipest/slipest.h"

#define LINE_MAX_CHARS 65536
#define COLS_MAX 512
#define LIST_MAX 64

typedef struct {
    const char *model, *estimator, *out, *in;
    const char *spec_hash;   /* --spec-hash: the structure the caller expects, NULL: not checked */
    double q[LIST_MAX], r[LIST_MAX], p0d[LIST_MAX], gains[LIST_MAX], params[LIST_MAX], lag[LIST_MAX];
    int nq, nr, np0, ng, nparams, nlag;
    double cutoff;
    int tustin; /* -1: not given */
    int diagnostics;
    long max_iter, n_ls;     /* MHE, 0: default */
    long horizon;            /* MHE: window length N, 0: the default */
    double tol, q_floor;     /* MHE, 0: default */
    double est_factor;       /* MHE, 0: default, < 0: off */
    int rti;                 /* MHE: 1 real-time iteration, 0: the model's default */
    slip_health_config_t health; /* every estimator's gate and divergence test, 0 members: the model's defaults */
} options_t;

static char line[LINE_MAX_CHARS];
static char tmp_path[4096];

static void usage(void)
{
    fprintf(stderr,
            "usage: slip_replay --model NAME --estimator ekf|ukf|smo|mhe --out OUT.csv [options] IN.csv\n"
            "  --params V,...    the vehicle's model parameters in the model's order (skid_steer r,b,min_wheel_speed;\n"
            "                    single_wheel r,min_speed); default: those the C was generated with\n"
            "  --spec-hash H     fail (exit 2) unless the compiled model has structure hash H (Python's\n"
            "                    Model.spec_hash)\n"
            "  --q V,V,...       process noise intensity per state (Q = diag(q) dt); default: the model's\n"
            "  --r V,V,...       measurement noise variance per measurement; default: the model's\n"
            "  --p0-diag V,...   initial covariance diagonal; default: the model's P0\n"
            "                    (the SMO: r and p0 of its innovation gate; it takes no --q)\n"
            "  --command-lag V,...  per input: the motor lag (s) of a commanded wheel speed, 0 for an encoder;\n"
            "                    commands pass the lag (slip_command_lag_step) before the estimator; default all 0\n"
            "  --gains V,...     SMO gains in the order of the model's smo_defaults->gain_names\n"
            "  --cutoff HZ       SMO low-pass cut-off\n"
            "  --filter zoh|tustin  SMO low-pass discretisation\n"
            "  --max-iter N      MHE Gauss-Newton iterations per step\n"
            "  --tol V           MHE convergence tolerance\n"
            "  --n-ls N          MHE line-search trials per iteration\n"
            "  --q-floor V       MHE floor of the window's process noise\n"
            "  --est-factor V|off  MHE error-estimate stop factor (Python's projected_gn_loop est_factor)\n"
            "  --rti             MHE: real-time iteration (one Gauss-Newton iteration per step)\n"
            "  --gate-probability P        innovation gate, in [0.5, 1] (1: no gate)\n"
            "  --divergence-probability P  divergence test, in [0.5, 1] (1: no test)\n"
            "  --reopen-after N            rejections of a group in a row after which it is accepted again\n"
            "  --divergence-window N       measured steps in the divergence window\n"
            "  --start-reopen S|inf        s: a held slip observable again after at least S held gets its\n"
            "                    prior covariance back (inf: never; the SMO refuses a finite S)\n"
            "  (health options not given: the model descriptor's health_defaults, Python's HealthOptions)\n"
            "  (SMO and MHE options not given: the model descriptor's defaults, the Python runners')\n"
            "  --horizon N       MHE: window length N steps (default: the model's; up to the build's SLIPEST_MHE_N_MAX)\n"
            "                    (N is fixed by the generated code; q/r/p0 as for the EKF)\n"
            "  --diagnostics     more columns: EKF/UKF nis, min_pivot, P_<state> (diagonal);\n"
            "                    SMO violation_<k>, bound_<k> per Lyapunov condition;\n"
            "                    MHE iterations, converged, cost, n_active, x_ekf_<state> (nan where no step)\n");
}

static int parse_list(const char *opt, const char *text, double *v, int *n)
{
    const char *p = text;
    *n = 0;
    while (*p) {
        char *end;
        double x;
        if (*n >= LIST_MAX) {
            fprintf(stderr, "slip_replay: %s: more than %d values\n", opt, LIST_MAX);
            return 0;
        }
        errno = 0;
        x = strtod(p, &end);
        if (end == p || (*end != ',' && *end != '\0') || !isfinite(x)) {
            fprintf(stderr, "slip_replay: %s: expected finite numbers separated by commas, got '%s'\n", opt, text);
            return 0;
        }
        v[(*n)++] = x;
        p = *end == ',' ? end + 1 : end;
    }
    if (*n == 0) {
        fprintf(stderr, "slip_replay: %s: no values\n", opt);
        return 0;
    }
    return 1;
}

static int parse_args(int argc, char **argv, options_t *o)
{
    int i;
    memset(o, 0, sizeof *o);
    o->tustin = -1; /* not given: the model's default */
    o->cutoff = 0.0; /* not given */
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage();
            exit(0);
        }
        if (strcmp(a, "--diagnostics") == 0) {
            o->diagnostics = 1;
            continue;
        }
        if (strcmp(a, "--rti") == 0) {
            o->rti = 1;
            continue;
        }
        if (a[0] == '-' && a[1] == '-') {
            if (v == NULL) {
                fprintf(stderr, "slip_replay: %s needs a value\n", a);
                return 0;
            }
            ++i;
            if (strcmp(a, "--model") == 0) {
                o->model = v;
            } else if (strcmp(a, "--estimator") == 0) {
                o->estimator = v;
            } else if (strcmp(a, "--out") == 0) {
                o->out = v;
            } else if (strcmp(a, "--q") == 0) {
                if (!parse_list(a, v, o->q, &o->nq)) return 0;
            } else if (strcmp(a, "--r") == 0) {
                if (!parse_list(a, v, o->r, &o->nr)) return 0;
            } else if (strcmp(a, "--params") == 0) {
                if (!parse_list(a, v, o->params, &o->nparams)) return 0;
            } else if (strcmp(a, "--spec-hash") == 0) {
                o->spec_hash = v;
            } else if (strcmp(a, "--command-lag") == 0) {
                if (!parse_list(a, v, o->lag, &o->nlag)) return 0;
            } else if (strcmp(a, "--p0-diag") == 0) {
                if (!parse_list(a, v, o->p0d, &o->np0)) return 0;
            } else if (strcmp(a, "--gains") == 0) {
                if (!parse_list(a, v, o->gains, &o->ng)) return 0;
            } else if (strcmp(a, "--cutoff") == 0) {
                char *end;
                o->cutoff = strtod(v, &end);
                if (end == v || *end != '\0' || !isfinite(o->cutoff) || !(o->cutoff > 0)) {
                    fprintf(stderr, "slip_replay: --cutoff: expected a number > 0, got '%s'\n", v);
                    return 0;
                }
            } else if (strcmp(a, "--max-iter") == 0 || strcmp(a, "--n-ls") == 0 || strcmp(a, "--horizon") == 0) {
                char *end;
                long n = strtol(v, &end, 10);
                if (end == v || *end != '\0' || n < 1 || n > 100000) {
                    fprintf(stderr, "slip_replay: %s: expected an integer >= 1, got '%s'\n", a, v);
                    return 0;
                }
                if (a[2] == 'm') {
                    o->max_iter = n;
                } else if (a[2] == 'h') {
                    o->horizon = n;
                } else {
                    o->n_ls = n;
                }
            } else if (strcmp(a, "--tol") == 0 || strcmp(a, "--q-floor") == 0) {
                char *end;
                double x = strtod(v, &end);
                if (end == v || *end != '\0' || !isfinite(x) || !(x > 0)) {
                    fprintf(stderr, "slip_replay: %s: expected a number > 0, got '%s'\n", a, v);
                    return 0;
                }
                if (a[2] == 't') {
                    o->tol = x;
                } else {
                    o->q_floor = x;
                }
            } else if (strcmp(a, "--gate-probability") == 0 || strcmp(a, "--divergence-probability") == 0) {
                char *end;
                double x = strtod(v, &end);
                if (end == v || *end != '\0' || !(x >= 0.5 && x <= 1)) {
                    fprintf(stderr, "slip_replay: %s: expected a probability in [0.5, 1], got '%s'\n", a, v);
                    return 0;
                }
                if (a[2] == 'g') {
                    o->health.gate_probability = x;
                } else {
                    o->health.divergence_probability = x;
                }
            } else if (strcmp(a, "--reopen-after") == 0 || strcmp(a, "--divergence-window") == 0) {
                char *end;
                long n = strtol(v, &end, 10);
                if (end == v || *end != '\0' || n < 1 || n > 1000000) {
                    fprintf(stderr, "slip_replay: %s: expected an integer >= 1, got '%s'\n", a, v);
                    return 0;
                }
                if (a[2] == 'r') {
                    o->health.reopen_after = (int32_t)n;
                } else {
                    o->health.divergence_window = (int32_t)n;
                }
            } else if (strcmp(a, "--start-reopen") == 0) {
                char *end;
                double x = strcmp(v, "inf") == 0 ? HUGE_VAL : strtod(v, &end);
                if ((strcmp(v, "inf") != 0 && (end == v || *end != '\0')) || !(x > 0)) {
                    fprintf(stderr, "slip_replay: --start-reopen: expected a number of seconds > 0 or inf, got '%s'\n", v);
                    return 0;
                }
                o->health.start_reopen_s = x;
            } else if (strcmp(a, "--est-factor") == 0) {
                char *end;
                double x = strtod(v, &end);
                if (strcmp(v, "off") == 0) {
                    o->est_factor = -1.0;
                } else if (end == v || *end != '\0' || !isfinite(x) || !(x > 0)) {
                    fprintf(stderr, "slip_replay: --est-factor: expected a number > 0 or off, got '%s'\n", v);
                    return 0;
                } else {
                    o->est_factor = x;
                }
            } else if (strcmp(a, "--filter") == 0) {
                if (strcmp(v, "zoh") == 0) {
                    o->tustin = 0;
                } else if (strcmp(v, "tustin") == 0) {
                    o->tustin = 1;
                } else {
                    fprintf(stderr, "slip_replay: --filter: zoh or tustin, got '%s'\n", v);
                    return 0;
                }
            } else {
                fprintf(stderr, "slip_replay: unknown option %s\n", a);
                return 0;
            }
        } else if (o->in == NULL) {
            o->in = a;
        } else {
            fprintf(stderr, "slip_replay: more than one input file ('%s', '%s')\n", o->in, a);
            return 0;
        }
    }
    if (o->model == NULL || o->estimator == NULL || o->out == NULL || o->in == NULL) {
        usage();
        return 0;
    }
    if (strcmp(o->estimator, "smo") == 0 && o->health.start_reopen_s != 0 && isfinite(o->health.start_reopen_s)) {
        fprintf(stderr, "slip_replay: --start-reopen: the SMO has no covariance to re-open (inf or leave it out)\n");
        return 0;
    }
    return 1;
}

/* Splits line (modified in place) at commas; start[i] = field text, col[i] = 1-based column. */
static int split(char *s, char **start, int *col, int max)
{
    int n = 0;
    char *p = s;
    for (;;) {
        char *c;
        if (n >= max) {
            return -1;
        }
        start[n] = p;
        col[n] = (int)(p - s) + 1;
        ++n;
        c = strchr(p, ',');
        if (c == NULL) {
            break;
        }
        *c = '\0';
        p = c + 1;
    }
    return n;
}

static char *trim(char *s)
{
    char *e;
    while (*s == ' ' || *s == '\t') {
        ++s;
    }
    e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t')) {
        *--e = '\0';
    }
    return s;
}

/* Reads one line; 1 ok, 0 EOF, -1 too long. Strips \n and \r. */
static int read_line(FILE *f)
{
    size_t n;
    if (fgets(line, sizeof line, f) == NULL) {
        return 0;
    }
    n = strlen(line);
    if (n == sizeof line - 1 && line[n - 1] != '\n' && !feof(f)) {
        return -1;
    }
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) {
        line[--n] = '\0';
    }
    return 1;
}

typedef struct {
    int kind; /* 0 ekf, 1 ukf, 2 smo, 3 mhe */
    slip_ekf_t ekf;
    slip_ukf_t ukf;
    slip_smo_t smo;
    slip_mhe_t mhe;
    slip_kalman_out_t kout;
    slip_smo_out_t sout;
    slip_mhe_out_t mout;
} estimator_t;

static estimator_t est; /* large: static in the tool (the library itself has no mutable globals) */

static const char *in_path;
static FILE *out_file;

/* 1 if path is absent or a regular file (not followed if a link), else 0 with errno EEXIST. */
static int replaceable(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0) {
        return errno == ENOENT;
    }
    if (!S_ISREG(st.st_mode)) {
        errno = EEXIST;
        return 0;
    }
    return 1;
}

/* The temporary output: out and tmp (out.tmp, maybe left by a killed run) must be absent or regular
 * files; tmp is created anew (O_EXCL: never a file that appeared in between). NULL after a message. */
static FILE *open_output(const char *out, const char *tmp)
{
    int fd;
    FILE *f;
    if (!replaceable(out) || !replaceable(tmp)) {
        const char *which = replaceable(out) ? tmp : out;
        fprintf(stderr, "slip_replay: --out: %s exists and is not a regular file (a folder, link, device or "
                        "pipe): not replaced\n", which);
        return NULL;
    }
    if (remove(tmp) != 0 && errno != ENOENT) {
        fprintf(stderr, "slip_replay: cannot remove %s: %s\n", tmp, strerror(errno));
        return NULL;
    }
    fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
    if (fd < 0 || (f = fdopen(fd, "w")) == NULL) {
        fprintf(stderr, "slip_replay: cannot write %s: %s\n", tmp, strerror(errno));
        if (fd >= 0) {
            close(fd);
        }
        return NULL;
    }
    return f;
}

static int fail(int lineno, int col, const char *fmt, const char *a, const char *b)
{
    fprintf(stderr, "%s:%d:%d: ", in_path, lineno, col);
    fprintf(stderr, fmt, a, b);
    fputc('\n', stderr);
    if (out_file != NULL) {
        fclose(out_file);
        out_file = NULL;
        remove(tmp_path);
    }
    return 2;
}

static const slip_real_t *current_state(void)
{
    switch (est.kind) {
    case 0: return slip_ekf_state(&est.ekf);
    case 1: return slip_ukf_state(&est.ukf);
    case 3: return slip_mhe_state(&est.mhe);
    default: return slip_smo_state(&est.smo);
    }
}

int main(int argc, char **argv)
{
    options_t o;
    const slip_model_t *m;
    FILE *in;
    char *fields[COLS_MAX];
    int fcol[COLS_MAX];
    int ncols, i, j, lineno = 1, r, rejected = 0;
    int t_col = -1, u_col[SLIP_NU_MAX], z_col[SLIP_NZ_MAX];
    slip_real_t q[SLIP_NX_MAX], rr[SLIP_NZ_MAX], p0[SLIP_NX_MAX * SLIP_NX_MAX], gains[LIST_MAX];
    slip_kalman_config_t kcfg = {NULL, NULL, NULL, NULL, NULL, {0, 0, 0, 0, 0}};
    slip_real_t params[SLIP_NP_MAX];
    slip_real_t x0[SLIP_NX_MAX], u[SLIP_NU_MAX], z[SLIP_NZ_MAX];
    uint8_t mask[SLIP_NZ_MAX];
    slip_command_lag_t lag;
    slip_real_t lag_tau[SLIP_NU_MAX], u_cmd[SLIP_NU_MAX];
    double t_prev = 0.0;     /* the previous row's time (rows must increase) */
    double t_state = 0.0;    /* the time of the estimator's state: the last accepted row */
    long row = 0;
    slip_status_t s = SLIP_OK;
    uint32_t warn = 0;
    int32_t n_cond = 0;

    if (!parse_args(argc, argv, &o)) {
        return 2;
    }
    in_path = o.in;
    m = slip_find_model(o.model);
    if (m == NULL) {
        fprintf(stderr, "slip_replay: --model: unknown model '%s'; compiled in:", o.model);
        for (i = 0; i < slip_model_count(); ++i) {
            fprintf(stderr, " %s", slip_model_at(i)->name);
        }
        fputc('\n', stderr);
        return 2;
    }
    if (o.spec_hash != NULL && slip_model_check_hash(m, o.spec_hash) != SLIP_OK) {
        fprintf(stderr, "slip_replay: model %s: the compiled C has structure hash %s, --spec-hash is %s: "
                        "regenerate the C from the model (slipest codegen)\n", m->name, m->spec_hash, o.spec_hash);
        return 2;
    }
    if (o.nparams && o.nparams != m->n_params) {
        fprintf(stderr, "slip_replay: --params: expected %d values for %s (", (int)m->n_params, m->name);
        for (i = 0; i < m->n_params; ++i) {
            fprintf(stderr, "%s%s", i ? ", " : "", m->param_names[i]);
        }
        fprintf(stderr, "), got %d\n", o.nparams);
        return 2;
    }
    for (i = 0; i < o.nparams; ++i) params[i] = (slip_real_t)o.params[i];
    if (strcmp(o.estimator, "ekf") == 0) {
        est.kind = 0;
    } else if (strcmp(o.estimator, "ukf") == 0) {
        est.kind = 1;
    } else if (strcmp(o.estimator, "smo") == 0) {
        est.kind = 2;
    } else if (strcmp(o.estimator, "mhe") == 0) {
        est.kind = 3;
    } else {
        fprintf(stderr, "slip_replay: --estimator: ekf, ukf, smo or mhe, got '%s'\n", o.estimator);
        return 2;
    }
    if (est.kind == 3) {
        int32_t hn = slip_mhe_horizon(m);
        if (hn == 0) {
            fprintf(stderr, "slip_replay: model %s has no generated MHE in this build (SLIP_ERR_MODEL; "
                            "generate it with slipest codegen --estimators all)\n", m->name);
            return 2;
        }
        if (o.horizon != 0 && (o.horizon < 1 || o.horizon > (long)slip_mhe_horizon_max())) {
            fprintf(stderr, "slip_replay: --horizon: this build's MHE holds N from 1 to %d, not %ld "
                            "(CMake SLIPEST_MHE_N_MAX)\n", (int)slip_mhe_horizon_max(), o.horizon);
            return 2;
        }
    }
    if (o.nlag && o.nlag != m->nu) {
        fprintf(stderr, "slip_replay: --command-lag: expected %d values for %s (one per input), got %d\n",
                (int)m->nu, m->name, o.nlag);
        return 2;
    }
    for (i = 0; i < m->nu; ++i) lag_tau[i] = (slip_real_t)(o.nlag ? o.lag[i] : 0.0);
    if (slip_command_lag_init(&lag, m->nu, lag_tau) != SLIP_OK) {
        fprintf(stderr, "slip_replay: --command-lag: each lag must be 0 (an encoder) or a time constant > 0 s "
                        "within the runtime's range (slipest.models.command.LAG_MAX)\n");
        return 2;
    }
    if (o.nq && o.nq != m->nx) {
        fprintf(stderr, "slip_replay: --q: expected %d values for %s, got %d\n", (int)m->nx, m->name, o.nq);
        return 2;
    }
    if (o.nr && o.nr != m->nz) {
        fprintf(stderr, "slip_replay: --r: expected %d values for %s, got %d\n", (int)m->nz, m->name, o.nr);
        return 2;
    }
    if (o.np0 && o.np0 != m->nx) {
        fprintf(stderr, "slip_replay: --p0-diag: expected %d values for %s, got %d\n", (int)m->nx, m->name, o.np0);
        return 2;
    }
    for (i = 0; i < o.nq; ++i) q[i] = (slip_real_t)o.q[i];
    for (i = 0; i < o.nr; ++i) rr[i] = (slip_real_t)o.r[i];
    for (i = 0; i < m->nx * m->nx; ++i) p0[i] = (slip_real_t)0;
    for (i = 0; i < o.np0; ++i) p0[i + i * m->nx] = (slip_real_t)o.p0d[i];
    kcfg.q = o.nq ? q : NULL;
    kcfg.r = o.nr ? rr : NULL;
    kcfg.p0 = o.np0 ? p0 : NULL;
    kcfg.params = o.nparams ? params : NULL;
    kcfg.health = o.health;
    if (est.kind == 2 && o.nq) {
        fprintf(stderr, "slip_replay: --q: the SMO reads no process noise (its gains bound the rates its gate "
                        "allows); give --r and --p0-diag only\n");
        return 2;
    }
    if (!m->has_default_tuning && ((est.kind != 2 && !o.nq) || !o.nr || !o.np0)) {
        fprintf(stderr, "slip_replay: model %s has no default tuning: give%s%s%s\n", m->name,
                o.nq || est.kind == 2 ? "" : " --q", o.nr ? "" : " --r", o.np0 ? "" : " --p0-diag");
        return 2;
    }
    if (est.kind == 2) {
        const slip_function_t *fs = slip_model_function(m, "smo_step");
        if (fs == NULL) {
            fprintf(stderr, "slip_replay: model %s has no generated smo_step\n", m->name);
            return 2;
        }
        if (o.ng == 0 || o.cutoff == 0.0 || o.tustin < 0) {
            slip_smo_config_t d;
            if (slip_smo_default_config(m, &d) != SLIP_OK) {
                fprintf(stderr, "slip_replay: model %s has no generated SMO defaults: give --gains, --cutoff and "
                        "--filter\n", m->name);
                return 2;
            }
            if (o.tustin < 0) {
                o.tustin = d.filter_method == SLIP_LPF_TUSTIN;
            }
            if (o.ng == 0) {
                for (i = 0; i < fs->numel_in[5]; ++i) {
                    o.gains[i] = (double)d.gains[i];
                }
                o.ng = fs->numel_in[5];
            }
            if (o.cutoff == 0.0) {
                o.cutoff = d.cutoff_hz;
            }
        }
        if (o.ng != fs->numel_in[5]) {
            fprintf(stderr, "slip_replay: --gains: expected %d values for the %s SMO, got %d\n",
                    (int)fs->numel_in[5], m->name, o.ng);
            return 2;
        }
    }

    in = fopen(o.in, "r");
    if (in == NULL) {
        fprintf(stderr, "%s: cannot open: %s\n", o.in, strerror(errno));
        return 2;
    }
    /* header */
    r = read_line(in);
    if (r <= 0) {
        fclose(in);
        return fail(1, 1, r < 0 ? "line too long%s%s" : "empty file: expected a header row%s%s", "", "");
    }
    if ((unsigned char)line[0] == 0xEF && (unsigned char)line[1] == 0xBB && (unsigned char)line[2] == 0xBF) {
        memmove(line, line + 3, strlen(line + 3) + 1); /* UTF-8 byte order mark */
    }
    ncols = split(line, fields, fcol, COLS_MAX);
    if (ncols < 0) {
        fclose(in);
        return fail(1, 1, "more than 512 columns%s%s", "", "");
    }
    for (j = 0; j < m->nu; ++j) u_col[j] = -1;
    for (j = 0; j < m->nz; ++j) z_col[j] = -1;
    for (i = 0; i < ncols; ++i) {
        char *name = trim(fields[i]);
        int k;
        if (strcmp(name, "t") == 0) {
            if (t_col >= 0) { fclose(in); return fail(1, fcol[i], "duplicate column '%s'%s", name, ""); }
            t_col = i;
        } else if (strncmp(name, "u_", 2) == 0 && (k = slip_input_index(m, name + 2)) >= 0) {
            if (u_col[k] >= 0) { fclose(in); return fail(1, fcol[i], "duplicate column '%s'%s", name, ""); }
            u_col[k] = i;
        } else if (strncmp(name, "z_", 2) == 0 && (k = slip_measurement_index(m, name + 2)) >= 0) {
            if (z_col[k] >= 0) { fclose(in); return fail(1, fcol[i], "duplicate column '%s'%s", name, ""); }
            z_col[k] = i;
        }
    }
    if (t_col < 0) {
        fclose(in);
        return fail(1, 1, "header: no column 't'%s%s", "", "");
    }
    for (j = 0; j < m->nu; ++j) {
        if (u_col[j] < 0) {
            fclose(in);
            return fail(1, 1, "header: no column 'u_%s' (input of model %s)", m->input_names[j], m->name);
        }
    }
    for (j = 0; j < m->nz; ++j) {
        if (z_col[j] < 0) {
            fclose(in);
            return fail(1, 1, "header: no column 'z_%s' (measurement of model %s)", m->measurement_names[j], m->name);
        }
    }

    if (strlen(o.out) + 5 > sizeof tmp_path) {
        fclose(in);
        fprintf(stderr, "slip_replay: --out: path too long\n");
        return 2;
    }
    sprintf(tmp_path, "%s.tmp", o.out);
    out_file = open_output(o.out, tmp_path);
    if (out_file == NULL) {
        fclose(in);
        return 2;
    }
    fprintf(out_file, "t");
    for (i = 0; i < m->nx; ++i) {
        fprintf(out_file, ",%s", m->state_names[i]);
    }
    fprintf(out_file, ",status");
    if (o.diagnostics) {
        if (est.kind == 3) {
            fprintf(out_file, ",iterations,converged,cost,n_active");
            for (i = 0; i < m->nx; ++i) {
                fprintf(out_file, ",x_ekf_%s", m->state_names[i]);
            }
        } else if (est.kind == 2) {
            n_cond = slip_model_function(m, "smo_step")->numel_out[2];
            for (i = 0; i < n_cond; ++i) {
                fprintf(out_file, ",violation_%d,bound_%d", (int)i, (int)i);
            }
        } else {
            fprintf(out_file, ",nis,min_pivot");
            for (i = 0; i < m->nx; ++i) {
                fprintf(out_file, ",P_%s", m->state_names[i]);
            }
        }
    }
    fprintf(out_file, "\n");

    while ((r = read_line(in)) != 0) {
        double t, v;
        char *end, *f;
        int n;
        const slip_real_t *x;
        ++lineno;
        if (r < 0) {
            fclose(in);
            return fail(lineno, 1, "line too long%s%s", "", "");
        }
        if (line[0] == '\0') {
            continue; /* blank line (e.g. at the end) */
        }
        n = split(line, fields, fcol, COLS_MAX);
        if (n != ncols) {
            char a[32], b[32];
            sprintf(a, "%d", n < 0 ? COLS_MAX : n);
            sprintf(b, "%d", ncols);
            fclose(in);
            return fail(lineno, n < 0 ? 1 : fcol[n - 1], "%s fields, the header has %s", a, b);
        }
        /* t */
        f = trim(fields[t_col]);
        t = strtod(f, &end);
        if (*f == '\0' || *end != '\0') {
            fclose(in);
            return fail(lineno, fcol[t_col], "t: expected a number, got '%s'%s", f, "");
        }
        if (!isfinite(t)) {
            fclose(in);
            return fail(lineno, fcol[t_col], "t: non-finite time '%s'%s", f, "");
        }
        if (row > 0 && !(t > t_prev)) {
            fclose(in);
            return fail(lineno, fcol[t_col], "t: time must increase strictly (got %s after the previous row)%s", f, "");
        }
        for (j = 0; j < m->nu; ++j) {
            int c = u_col[j];
            f = trim(fields[c]);
            v = strtod(f, &end);
            if (*f == '\0' || *end != '\0') {
                fclose(in);
                return fail(lineno, fcol[c], "u_%s: expected a number, got '%s'", m->input_names[j], f);
            }
            if (!isfinite(v)) {
                fclose(in);
                return fail(lineno, fcol[c], "u_%s: non-finite input '%s'", m->input_names[j], f);
            }
            u_cmd[j] = (slip_real_t)v;
        }
        /* commanded inputs through the motor lag (encoders as they are), over the time since the previous row */
        if (slip_command_lag_step(&lag, u_cmd, (slip_real_t)(t - t_prev), u) != SLIP_OK) {
            fclose(in);
            return fail(lineno, fcol[t_col], "t: the interval since the previous row is out of the motor lag's "
                        "range%s%s", "", "");
        }
        for (j = 0; j < m->nz; ++j) {
            int c = z_col[j];
            f = trim(fields[c]);
            if (*f == '\0') {
                z[j] = (slip_real_t)0;
                mask[j] = 0;
                continue;
            }
            v = strtod(f, &end);
            if (*end != '\0') {
                fclose(in);
                return fail(lineno, fcol[c], "z_%s: expected a number, empty or nan, got '%s'", m->measurement_names[j], f);
            }
            if (isnan(v)) {
                z[j] = (slip_real_t)0;
                mask[j] = 0;
            } else if (!isfinite(v)) {
                fclose(in);
                return fail(lineno, fcol[c], "z_%s: infinite measurement '%s' (leave it empty or nan if missing)",
                            m->measurement_names[j], f);
            } else {
                z[j] = (slip_real_t)v;
                mask[j] = 1;
            }
        }
        if (row == 0) {
            slip_initial_state(m, z, mask, x0);
            if (est.kind == 2) {
                slip_smo_config_t scfg;
                for (i = 0; i < o.ng; ++i) {
                    gains[i] = (slip_real_t)o.gains[i];
                }
                scfg.gains = gains;
                scfg.cutoff_hz = (slip_real_t)o.cutoff;
                scfg.filter_method = o.tustin ? SLIP_LPF_TUSTIN : SLIP_LPF_ZOH;
                scfg.x0 = x0;
                scfg.dt = 0; /* designed for each new dt, as the Python runner */
                scfg.params = kcfg.params;
                scfg.r = kcfg.r; /* the gate's tuning (NULL: the model's) */
                scfg.p0 = kcfg.p0;
                scfg.health = o.health;
                s = slip_smo_init(&est.smo, m, &scfg);
                if (s == SLIP_OK) {
                    s = slip_smo_reset(&est.smo, x0, z, mask);
                }
            } else if (est.kind == 3) {
                slip_mhe_config_t mcfg;
                memset(&mcfg, 0, sizeof mcfg);
                mcfg.q = kcfg.q;
                mcfg.r = kcfg.r;
                mcfg.p0 = kcfg.p0;
                mcfg.x0 = x0;
                mcfg.max_iter = (int32_t)o.max_iter;
                mcfg.n_ls = (int32_t)o.n_ls;
                mcfg.tol = o.tol;
                mcfg.q_floor = o.q_floor;
                mcfg.est_factor = o.est_factor;
                mcfg.params = kcfg.params;
                mcfg.N = (int32_t)o.horizon; /* 0: the default window */
                mcfg.rti = o.rti ? 1 : 0;
                mcfg.health = o.health;
                s = slip_mhe_init(&est.mhe, m, &mcfg);
            } else {
                kcfg.x0 = x0;
                s = est.kind == 0 ? slip_ekf_init(&est.ekf, m, &kcfg) : slip_ukf_init(&est.ukf, m, &kcfg);
            }
            if (s != SLIP_OK) {
                fprintf(stderr, "slip_replay: %s %s init failed: %s\n", m->name, o.estimator, slip_status_name(s));
                fclose(in);
                fclose(out_file);
                out_file = NULL;
                remove(tmp_path);
                return 2;
            }
        } else {
            /* after a rejected step the state is still that of the last accepted row: predict from there,
               as slipest estimate and slipest.c's run do */
            slip_real_t dt = (slip_real_t)(t - t_state);
            switch (est.kind) {
            case 0: s = slip_ekf_step(&est.ekf, u, z, mask, dt, &est.kout); warn = est.kout.warnings; break;
            case 1: s = slip_ukf_step(&est.ukf, u, z, mask, dt, &est.kout); warn = est.kout.warnings; break;
            case 3: s = slip_mhe_step(&est.mhe, u, z, mask, dt, &est.mout); warn = est.mout.warnings; break;
            default: s = slip_smo_step(&est.smo, u, z, mask, dt, &est.sout); warn = est.sout.warnings; break;
            }
        }
        /* status: the warning bits of the step (the return is the most severe, the bits are all of them) */
        x = current_state();
        fprintf(out_file, "%.17g", t);
        for (i = 0; i < m->nx; ++i) {
            fprintf(out_file, ",%.17g", (double)x[i]);
        }
        if (slip_status_is_error(s)) {
            ++rejected;
            fprintf(out_file, ",%d", (int)s);
        } else {
            fprintf(out_file, ",%u", row == 0 ? 0u : (unsigned)warn);
        }
        if (o.diagnostics) {
            int have = row > 0 && !slip_status_is_error(s);
            if (est.kind == 3) {
                if (have) {
                    fprintf(out_file, ",%d,%d,%.17g,%d", (int)est.mout.iterations, (int)est.mout.converged,
                            (double)est.mout.cost, (int)est.mout.n_active);
                    for (i = 0; i < m->nx; ++i) {
                        fprintf(out_file, ",%.17g", (double)est.mout.x_ekf[i]);
                    }
                } else {
                    fprintf(out_file, ",nan,nan,nan,nan");
                    for (i = 0; i < m->nx; ++i) {
                        fprintf(out_file, ",nan");
                    }
                }
            } else if (est.kind == 2) {
                for (i = 0; i < n_cond; ++i) {
                    if (have) {
                        fprintf(out_file, ",%.17g,%.17g", (double)est.sout.violation[i], (double)est.sout.bound[i]);
                    } else {
                        fprintf(out_file, ",nan,nan");
                    }
                }
            } else if (have) {
                fprintf(out_file, ",%.17g,%.17g", (double)est.kout.nis, (double)est.kout.min_pivot);
                for (i = 0; i < m->nx; ++i) {
                    fprintf(out_file, ",%.17g", (double)est.kout.p_diag[i]);
                }
            } else {
                fprintf(out_file, ",nan,nan");
                for (i = 0; i < m->nx; ++i) {
                    fprintf(out_file, ",nan");
                }
            }
        }
        fprintf(out_file, "\n");
        t_prev = t;
        if (!slip_status_is_error(s)) {
            t_state = t;
        }
        ++row;
    }
    fclose(in);
    if (row == 0) {
        return fail(lineno, 1, "no data rows after the header%s%s", "", "");
    }
    if (fflush(out_file) != 0 || fsync(fileno(out_file)) != 0 || fclose(out_file) != 0
        || !replaceable(o.out) || rename(tmp_path, o.out) != 0) {
        out_file = NULL;
        remove(tmp_path);
        fprintf(stderr, "slip_replay: cannot write %s: %s\n", o.out, strerror(errno));
        return 2;
    }
    out_file = NULL;
    { /* the health counters (Python's RunResult.health), one line on stdout */
        const slip_health_counters_t *h = est.kind == 0   ? slip_ekf_health(&est.ekf)
                                          : est.kind == 1 ? slip_ukf_health(&est.ukf)
                                          : est.kind == 2 ? slip_smo_health(&est.smo)
                                                          : slip_mhe_health(&est.mhe);
        if (h != NULL) {
            printf("health: steps %u, gated_steps %u, reopened %u, diverged_steps %u, rejected_steps %u, "
                   "start_reopened %u, gated_channels", (unsigned)h->steps, (unsigned)h->gated_steps,
                   (unsigned)h->reopened, (unsigned)h->diverged_steps, (unsigned)h->rejected_steps,
                   (unsigned)h->start_reopened);
            for (i = 0; i < m->nz; ++i) {
                printf(" %s:%u", m->measurement_names[i], (unsigned)h->gated_channels[i]);
            }
            printf("\n");
        }
    }
    if (rejected) {
        fprintf(stderr, "slip_replay: %d step(s) rejected by the runtime (negative status), state kept there\n",
                rejected);
        return 3;
    }
    return 0;
}
