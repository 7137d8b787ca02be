/* The emulator: one FMI 2.0 Co-Simulation FMU served as a DCP 1.0 slave over UDP/IPv4.
 *
 * hardware/serve.py extracts the FMU, writes the .dcpx and a plain-text configuration, and
 * starts this program with it. The DCP state machine is hardware/dcp/dcp_slave.c; this file
 * is the host around it: the FMU (dlopen), the sockets, the pacing and the safe hold.
 *
 * NRT: one fmi2DoStep per STC_do_step. SRT: the FMU is stepped at its communication step on
 * an absolute time grid: until `spin_us` before the tick the emulator waits in ppoll() on its
 * sockets (so requests such as INF_state are answered at once, not at the next tick), then it
 * busy-waits to the tick (a sleeping thread wakes with the kernel's timer slack and scheduling
 * latency, tens of microseconds on a loaded machine; the short spin absorbs that). Each tick
 * takes the newest inputs, steps, and sends the outputs as DAT_input_output. The model's time
 * is steps x resolution, t_k = k h, as the co-simulation master keeps it (bit-identical runs).
 *
 * Real time (what the bench measured to matter, hardware/README.md): timer slack 1 ns,
 * mlockall and a pre-faulted stack (no page fault in a tick), SCHED_FIFO at `rt_priority`
 * when permitted (a woken emulator then preempts the machine's ordinary processes at once),
 * optionally one CPU (`cpu`). Each is logged as it succeeds or fails.
 *
 * Configuration lines (one item each): library PATH | instance NAME | guid GUID | resources URI
 * | uuid HEX32 | resolution NUM DEN | bind IP | port N | master IP PORT | modes SRT,NRT |
 * watchdog_ms N | spin_us N | rt_priority N | cpu N | mlock 0|1 | log PATH | timing PATH |
 * summary PATH | var DCP_VR i|o|p DCP_TYPE R|I|B FMI_VR START NAME | hold DCP_VR VALUE |
 * data_window N | heartbeat_ms N | key_file PATH | limit_mode clamp|refuse | limit DCP_VR MIN MAX |
 * rate DCP_VR UNITS_PER_S
 *
 * Command limits (the slave's own, whatever the master sends): an input outside its .dcpx
 * min/max is clamped to it (limit_mode clamp, the default) or refused (refuse: the previous
 * value stays); a rate limit caps its change to rate x the model time since the previous
 * value; a non-finite value is always refused. Each is counted per input (summary "limits")
 * and logged (`limit`, the first time and every 1000th).
 *
 * Faults of the slave's own end in the safe hold before it exits: SIGTERM, SIGINT, SIGHUP and
 * the death of its parent (PR_SET_PDEATHSIG: SIGHUP) in CONFIGURED..SENDING_D apply the hold
 * inputs and send NTF_state_changed(ERRORHANDLING) to the master, then the summary is written
 * with the state the slave ended in.
 */
#define _GNU_SOURCE /* ppoll, sched_setaffinity, prctl */
#include <dlfcn.h>
#include <errno.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <unistd.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>

#include "fmi2Functions.h"

#include "dcp.h"
#include "dcp_slave.h"
#include "dcp_udp.h"

#define MAX_VARS 1024
#define MAX_FDS 8

typedef struct {
    uint64_t dcp_vr;
    char causality;          /* i, o, p */
    uint8_t dcp_type;
    char fmi_type;           /* R, I, B */
    fmi2ValueReference fmi_vr;
    double start;
    double value;            /* current value (inputs, parameters, outputs), as a double */
    int set;                 /* a parameter the master set (only those go to the FMU) */
    int hold;                /* applied in safe hold */
    double hold_value;
    char name[128];
    /* command limits: NAN = none; rate in units/s, 0 = none */
    double min, max, rate;
    double last_set_t;       /* model time of the previous value (rate limit) */
    uint64_t clamped, refused, rate_limited;
} var;

typedef struct {
    /* configuration */
    char library[4096], instance[128], guid[256], resources[4096], log_path[4096],
        timing_path[4096], summary_path[4096], bind_ip[64], master_ip[64];
    uint8_t uuid[16];
    uint32_t res_num, res_den;
    uint16_t port, master_port;
    uint8_t modes;
    long watchdog_ms, spin_us;
    int rt_priority, cpu, mlock;
    var vars[MAX_VARS];
    int n_vars;
    /* runtime */
    void *dl;
    fmi2Component fmu;
    int in_init_mode, terminated;
    uint64_t ticks;          /* resolution steps done: the model's time is ticks x resolution */
    double t;                /* simulation time, s */
    dcp_slave *slave;
    int fds[MAX_FDS];
    int n_fds;
    FILE *log, *timing;
    int srt_active, srt_stepping, regrid;
    uint8_t last_ntf;
    int64_t grid0_ns, period_ns;
    uint64_t tick;
    uint64_t rejected_hosts, deadline_misses, steps_done;
    uint32_t data_window;
    long heartbeat_ms;       /* the .dcpx's Heartbeat; 0 = not monitored */
    char key_file[4096];
    int limit_refuse;        /* limit_mode refuse (else clamp) */
    int exit_signal;         /* the signal that ended the run */
    uint8_t state_at_signal;
    pid_t parent;
    uint64_t stale_input_ticks, inputs_seen; /* SRT steps with no new input since the last */
    int64_t max_late_ns;
    /* FMI functions */
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetRealTYPE *get_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2GetBooleanTYPE *get_boolean;
} emulator;

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig) { stop_requested = sig; }

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "dcp_slave: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
    exit(2);
}

/* The event log the bench and the tests read: monotonic ns, an event, key=value pairs. */
static void log_event(emulator *e, const char *fmt, ...)
{
    if (!e->log) return;
    va_list ap;
    va_start(ap, fmt);
    fprintf(e->log, "%lld ", (long long)dcp_now_ns());
    vfprintf(e->log, fmt, ap);
    fprintf(e->log, "\n");
    fflush(e->log);
    va_end(ap);
}

/* ---- configuration ---- */

static void read_config(emulator *e, const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) die("cannot read the configuration %s: %s", path, strerror(errno));
    char line[8192];
    int lineno = 0;
    strcpy(e->bind_ip, "127.0.0.1");
    strcpy(e->master_ip, "127.0.0.1");
    e->watchdog_ms = 49; /* + one tick: the safe hold within 50 ms of the last input */
    e->spin_us = 80;
    e->cpu = -1;
    e->modes = (1 << DCP_OPMODE_SRT) | (1 << DCP_OPMODE_NRT);
    while (fgets(line, sizeof line, f)) {
        lineno++;
        line[strcspn(line, "\r\n")] = 0;
        char key[32] = {0};
        int off = 0;
        if (sscanf(line, "%31s %n", key, &off) < 1 || key[0] == '#') continue;
        const char *rest = line + off;
        int ok = 1;
        if (!strcmp(key, "library")) snprintf(e->library, sizeof e->library, "%s", rest);
        else if (!strcmp(key, "instance")) snprintf(e->instance, sizeof e->instance, "%s", rest);
        else if (!strcmp(key, "guid")) snprintf(e->guid, sizeof e->guid, "%s", rest);
        else if (!strcmp(key, "resources")) snprintf(e->resources, sizeof e->resources, "%s", rest);
        else if (!strcmp(key, "log")) snprintf(e->log_path, sizeof e->log_path, "%s", rest);
        else if (!strcmp(key, "timing")) snprintf(e->timing_path, sizeof e->timing_path, "%s", rest);
        else if (!strcmp(key, "summary")) snprintf(e->summary_path, sizeof e->summary_path, "%s", rest);
        else if (!strcmp(key, "bind")) ok = sscanf(rest, "%63s", e->bind_ip) == 1;
        else if (!strcmp(key, "port")) { unsigned p; ok = sscanf(rest, "%u", &p) == 1 && p < 65536; e->port = (uint16_t)p; }
        else if (!strcmp(key, "master")) { unsigned p; ok = sscanf(rest, "%63s %u", e->master_ip, &p) == 2 && p < 65536; e->master_port = (uint16_t)p; }
        else if (!strcmp(key, "resolution")) ok = sscanf(rest, "%u %u", &e->res_num, &e->res_den) == 2 && e->res_num && e->res_den;
        else if (!strcmp(key, "watchdog_ms")) ok = sscanf(rest, "%ld", &e->watchdog_ms) == 1 && e->watchdog_ms >= 0;
        else if (!strcmp(key, "spin_us")) ok = sscanf(rest, "%ld", &e->spin_us) == 1 && e->spin_us >= 0;
        else if (!strcmp(key, "rt_priority")) ok = sscanf(rest, "%d", &e->rt_priority) == 1 && e->rt_priority >= 0 && e->rt_priority <= 99;
        else if (!strcmp(key, "cpu")) ok = sscanf(rest, "%d", &e->cpu) == 1 && e->cpu >= -1;
        else if (!strcmp(key, "mlock")) ok = sscanf(rest, "%d", &e->mlock) == 1;
        else if (!strcmp(key, "modes")) {
            e->modes = 0;
            if (strstr(rest, "SRT")) e->modes |= 1 << DCP_OPMODE_SRT;
            if (strstr(rest, "NRT")) e->modes |= 1 << DCP_OPMODE_NRT;
            ok = e->modes != 0;
        } else if (!strcmp(key, "uuid")) {
            ok = strlen(rest) >= 32;
            for (int i = 0; ok && i < 16; i++) { unsigned v; ok = sscanf(rest + 2 * i, "%2x", &v) == 1; e->uuid[i] = (uint8_t)v; }
        } else if (!strcmp(key, "var")) {
            if (e->n_vars >= MAX_VARS) die("%s:%d: more than %d variables", path, lineno, MAX_VARS);
            var *v = &e->vars[e->n_vars];
            unsigned long long vr;
            unsigned type, fvr;
            int n = 0;
            ok = sscanf(rest, "%llu %c %u %c %u %lf %n", &vr, &v->causality, &type, &v->fmi_type, &fvr, &v->start, &n) == 6 &&
                 strchr("iop", v->causality) && strchr("RIB", v->fmi_type) && dcp_type_size((uint8_t)type);
            if (ok) {
                v->dcp_vr = vr;
                v->dcp_type = (uint8_t)type;
                v->fmi_vr = fvr;
                v->value = v->start;
                v->min = v->max = NAN;
                snprintf(v->name, sizeof v->name, "%s", rest + n);
                e->n_vars++;
            }
        } else if (!strcmp(key, "heartbeat_ms")) {
            ok = sscanf(rest, "%ld", &e->heartbeat_ms) == 1 && e->heartbeat_ms >= 0;
        } else if (!strcmp(key, "data_window")) {
            ok = sscanf(rest, "%u", &e->data_window) == 1;
        } else if (!strcmp(key, "key_file")) {
            snprintf(e->key_file, sizeof e->key_file, "%s", rest);
        } else if (!strcmp(key, "limit_mode")) {
            ok = !strcmp(rest, "clamp") || !strcmp(rest, "refuse");
            e->limit_refuse = !strcmp(rest, "refuse");
        } else if (!strcmp(key, "limit") || !strcmp(key, "rate")) {
            unsigned long long vr;
            double a = NAN, b = NAN;
            int limit = !strcmp(key, "limit");
            ok = limit ? sscanf(rest, "%llu %lf %lf", &vr, &a, &b) == 3
                       : sscanf(rest, "%llu %lf", &vr, &a) == 2 && a > 0;
            var *v = NULL;
            for (int i = 0; ok && i < e->n_vars; i++)
                if (e->vars[i].dcp_vr == vr && e->vars[i].causality == 'i') v = &e->vars[i];
            if (ok && !v) die("%s:%d: %s names vr %llu, which is not an input", path, lineno, key, vr);
            if (ok && limit) { v->min = a; v->max = b; }
            else if (ok) v->rate = a;
        } else if (!strcmp(key, "hold")) {
            unsigned long long vr;
            double value;
            ok = sscanf(rest, "%llu %lf", &vr, &value) == 2;
            int found = 0;
            for (int i = 0; ok && i < e->n_vars; i++)
                if (e->vars[i].dcp_vr == vr && e->vars[i].causality == 'i') {
                    e->vars[i].hold = 1;
                    e->vars[i].hold_value = value;
                    found = 1;
                }
            if (ok && !found) die("%s:%d: hold names vr %llu, which is not an input", path, lineno, vr);
        } else die("%s:%d: unknown item '%s'", path, lineno, key);
        if (!ok) die("%s:%d: malformed '%s' line", path, lineno, key);
    }
    fclose(f);
    if (!e->library[0] || !e->instance[0] || !e->res_num) die("%s: library, instance and resolution are required", path);
}

/* ---- the FMU ---- */

static void fmu_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                       fmi2String category, fmi2String message, ...)
{
    (void)env;
    if (status == fmi2OK) return;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "dcp_slave: FMU %s [%s]: ", instance ? instance : "?", category ? category : "");
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static void *sym(emulator *e, const char *name)
{
    void *p = dlsym(e->dl, name);
    if (!p) die("%s has no %s: not an FMI 2.0 co-simulation binary", e->library, name);
    return p;
}

static void load_fmu(emulator *e)
{
    e->dl = dlopen(e->library, RTLD_NOW | RTLD_LOCAL);
    if (!e->dl) die("cannot load %s: %s", e->library, dlerror());
    e->instantiate = (fmi2InstantiateTYPE *)sym(e, "fmi2Instantiate");
    e->setup_experiment = (fmi2SetupExperimentTYPE *)sym(e, "fmi2SetupExperiment");
    e->enter_init = (fmi2EnterInitializationModeTYPE *)sym(e, "fmi2EnterInitializationMode");
    e->exit_init = (fmi2ExitInitializationModeTYPE *)sym(e, "fmi2ExitInitializationMode");
    e->do_step = (fmi2DoStepTYPE *)sym(e, "fmi2DoStep");
    e->terminate = (fmi2TerminateTYPE *)sym(e, "fmi2Terminate");
    e->free_instance = (fmi2FreeInstanceTYPE *)sym(e, "fmi2FreeInstance");
    e->set_real = (fmi2SetRealTYPE *)sym(e, "fmi2SetReal");
    e->set_integer = (fmi2SetIntegerTYPE *)sym(e, "fmi2SetInteger");
    e->set_boolean = (fmi2SetBooleanTYPE *)sym(e, "fmi2SetBoolean");
    e->get_real = (fmi2GetRealTYPE *)sym(e, "fmi2GetReal");
    e->get_integer = (fmi2GetIntegerTYPE *)sym(e, "fmi2GetInteger");
    e->get_boolean = (fmi2GetBooleanTYPE *)sym(e, "fmi2GetBoolean");
}

static const fmi2CallbackFunctions CALLBACKS = {fmu_logger, calloc, free, NULL, NULL};

/* Write the values of every variable of causality c (or only the held ones) to the FMU. */
static int push(emulator *e, char c, int held_only)
{
    if (!e->fmu) return 0;
    for (int i = 0; i < e->n_vars; i++) {
        var *v = &e->vars[i];
        if (v->causality != c || (held_only && !v->hold) || (c == 'p' && !v->set)) continue;
        fmi2Status s;
        if (v->fmi_type == 'R') { fmi2Real x = v->value; s = e->set_real(e->fmu, &v->fmi_vr, 1, &x); }
        else if (v->fmi_type == 'I') { fmi2Integer x = (fmi2Integer)v->value; s = e->set_integer(e->fmu, &v->fmi_vr, 1, &x); }
        else { fmi2Boolean x = v->value != 0.0; s = e->set_boolean(e->fmu, &v->fmi_vr, 1, &x); }
        if (s > fmi2Warning) {
            fprintf(stderr, "dcp_slave: fmi2Set* of %s failed (status %d)\n", v->name, (int)s);
            return -1;
        }
    }
    return 0;
}

static int pull_outputs(emulator *e)
{
    for (int i = 0; i < e->n_vars; i++) {
        var *v = &e->vars[i];
        if (v->causality != 'o') continue;
        fmi2Status s;
        if (v->fmi_type == 'R') { fmi2Real x; s = e->get_real(e->fmu, &v->fmi_vr, 1, &x); v->value = x; }
        else if (v->fmi_type == 'I') { fmi2Integer x; s = e->get_integer(e->fmu, &v->fmi_vr, 1, &x); v->value = x; }
        else { fmi2Boolean x; s = e->get_boolean(e->fmu, &v->fmi_vr, 1, &x); v->value = x ? 1.0 : 0.0; }
        if (s > fmi2Warning) {
            fprintf(stderr, "dcp_slave: fmi2Get* of %s failed (status %d)\n", v->name, (int)s);
            return -1;
        }
    }
    return 0;
}

static void free_fmu(emulator *e)
{
    if (!e->fmu) return;
    if (!e->terminated) e->terminate(e->fmu);
    e->free_instance(e->fmu);
    e->fmu = NULL;
}

static int leave_init_mode(emulator *e)
{
    if (!e->in_init_mode) return 0;
    if (push(e, 'i', 0) != 0 || e->exit_init(e->fmu) > fmi2Warning) return -1;
    e->in_init_mode = 0;
    return pull_outputs(e);
}

/* One fmi2DoStep over `steps` x resolution. Time is counted in resolution steps, t_k = k h,
 * as the co-simulation master keeps it: a sum of steps would drift from k h in the last bits
 * and a time-dependent model (sensor drift) would not be bit-identical to the in-process run. */
static int fmu_step(emulator *e, uint32_t steps)
{
    uint32_t num, den;
    dcp_slave_resolution(e->slave, &num, &den);
    double res = (double)num / den, h = (double)steps * num / den;
    if (push(e, 'i', 0) != 0) return -1;
    fmi2Status s = e->do_step(e->fmu, e->t, h, fmi2True);
    if (s > fmi2Warning) {
        fprintf(stderr, "dcp_slave: fmi2DoStep at t=%.6f s failed (status %d)\n", e->t, (int)s);
        return -1;
    }
    e->steps_done++;
    e->ticks += steps;
    e->t = (double)e->ticks * res;
    return pull_outputs(e);
}

/* ---- DCP callbacks ---- */

static var *find(emulator *e, uint64_t vr)
{
    for (int i = 0; i < e->n_vars; i++)
        if (e->vars[i].dcp_vr == vr) return &e->vars[i];
    return NULL;
}

static double native_to_double(uint8_t type, const void *p)
{
    double d = 0;
    dcp_convert(type, p, DCP_FLOAT64, &d);
    if (type == DCP_UINT64) { uint64_t u; memcpy(&u, p, 8); d = (double)u; }
    if (type == DCP_INT64) { int64_t i; memcpy(&i, p, 8); d = (double)i; }
    return d;
}

static void double_to_native(uint8_t type, double d, void *p)
{
    switch (type) {
    case DCP_UINT8: { uint8_t x = (uint8_t)d; memcpy(p, &x, 1); break; }
    case DCP_UINT16: { uint16_t x = (uint16_t)d; memcpy(p, &x, 2); break; }
    case DCP_UINT32: { uint32_t x = (uint32_t)d; memcpy(p, &x, 4); break; }
    case DCP_UINT64: { uint64_t x = (uint64_t)d; memcpy(p, &x, 8); break; }
    case DCP_INT8: { int8_t x = (int8_t)d; memcpy(p, &x, 1); break; }
    case DCP_INT16: { int16_t x = (int16_t)d; memcpy(p, &x, 2); break; }
    case DCP_INT32: { int32_t x = (int32_t)d; memcpy(p, &x, 4); break; }
    case DCP_INT64: { int64_t x = (int64_t)d; memcpy(p, &x, 8); break; }
    case DCP_FLOAT32: { float x = (float)d; memcpy(p, &x, 4); break; }
    default: memcpy(p, &d, 8); break;
    }
}

static void log_limit(emulator *e, const var *v, const char *what, uint64_t count, double sent,
                      double applied)
{
    if (count == 1 || count % 1000 == 0)
        log_event(e, "limit name=%s what=%s count=%llu sent=%.17g applied=%.17g t=%.9f", v->name,
                  what, (unsigned long long)count, sent, applied, e->t);
}

/* The value an input takes for a commanded one: within min/max (clamped, or the previous value
 * kept when refusing) and within the rate limit (rate x the model time since the previous
 * application); never a non-finite one. */
static double limited_input(emulator *e, var *v, double sent)
{
    double x = sent;
    if (!isfinite(x)) {
        v->refused++;
        log_limit(e, v, "refused_not_finite", v->refused, sent, v->value);
        return v->value;
    }
    if ((!isnan(v->min) && x < v->min) || (!isnan(v->max) && x > v->max)) {
        if (e->limit_refuse) {
            v->refused++;
            log_limit(e, v, "refused", v->refused, sent, v->value);
            return v->value;
        }
        x = !isnan(v->min) && x < v->min ? v->min : v->max;
        v->clamped++;
        log_limit(e, v, "clamped", v->clamped, sent, x);
    }
    if (v->rate > 0) { /* from the value in force: the start value before the first */
        uint32_t num, den;
        dcp_slave_resolution(e->slave, &num, &den);
        double dt = e->t - v->last_set_t, res = den ? (double)num / den : 0;
        if (dt < res) dt = res; /* a new value no sooner than one resolution step */
        double step = v->rate * dt;
        if (fabs(x - v->value) > step) {
            double y = x > v->value ? v->value + step : v->value - step;
            v->rate_limited++;
            log_limit(e, v, "rate_limited", v->rate_limited, x, y);
            x = y;
        }
    }
    return x;
}

static int op_set_value(void *ctx, uint64_t vr, uint8_t type, const void *value)
{
    emulator *e = ctx;
    var *v = find(e, vr);
    if (!v) return -1;
    double x = native_to_double(type, value);
    if (v->causality == 'i') {
        x = limited_input(e, v, x);
        v->last_set_t = e->t; /* the rate counts from each application, refused ones too */
    }
    v->value = x;
    if (v->causality == 'p') v->set = 1;
    return 0;
}

static int op_get_value(void *ctx, uint64_t vr, uint8_t type, void *value)
{
    var *v = find(ctx, vr);
    if (!v) return -1;
    double_to_native(type, v->value, value);
    return 0;
}

static uint16_t op_check_prepare(void *ctx, dcp_slave *s)
{
    emulator *e = ctx;
    uint32_t steps = dcp_slave_output_steps(s);
    (void)steps;
    dcp_endpoint src[MAX_FDS];
    int n = dcp_slave_source_endpoints(s, src, MAX_FDS - 1);
    uint32_t bind_ip = 0;
    dcp_parse_ipv4(e->bind_ip, &bind_ip);
    for (int i = 0; i < n; i++)
        if (src[i].ip && src[i].ip != bind_ip) return DCP_E_INVALID_NETWORK_INFORMATION;
    return 0;
}

static void close_data_ports(emulator *e)
{
    for (int i = 1; i < e->n_fds; i++) dcp_udp_close(e->fds[i]);
    e->n_fds = 1;
}

static int op_prepare(void *ctx)
{
    emulator *e = ctx;
    dcp_endpoint src[MAX_FDS];
    int n = dcp_slave_source_endpoints(e->slave, src, MAX_FDS - 1);
    close_data_ports(e);
    for (int i = 0; i < n; i++) {
        if (src[i].port == e->port) continue; /* inputs on the control port */
        int dup = 0;
        for (int j = 0; j < i; j++) dup |= src[j].port == src[i].port;
        if (dup) continue;
        char err[256];
        int fd = dcp_udp_open(e->bind_ip, src[i].port, err, sizeof err);
        if (fd < 0) {
            fprintf(stderr, "dcp_slave: %s\n", err);
            return -1;
        }
        e->fds[e->n_fds++] = fd;
        log_event(e, "data_port port=%u", src[i].port);
    }
    return 0;
}

static int op_configure(void *ctx)
{
    emulator *e = ctx;
    free_fmu(e);
    e->fmu = e->instantiate(e->instance, fmi2CoSimulation, e->guid, e->resources, &CALLBACKS,
                            fmi2False, fmi2False);
    if (!e->fmu) { fprintf(stderr, "dcp_slave: fmi2Instantiate failed\n"); return -1; }
    e->terminated = 0;
    e->t = 0.0;
    e->ticks = 0;
    if (e->setup_experiment(e->fmu, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return -1;
    if (push(e, 'p', 0) != 0) return -1;
    if (e->enter_init(e->fmu) > fmi2Warning) return -1;
    e->in_init_mode = 1;
    return push(e, 'i', 0);
}

static int op_initialize(void *ctx) { return leave_init_mode(ctx); }

static int op_run(void *ctx, int64_t start_time, uint8_t state)
{
    emulator *e = ctx;
    if (leave_init_mode(e) != 0) return -1;
    if (dcp_slave_op_mode(e->slave) == DCP_OPMODE_NRT) {
        log_event(e, "run state=%s mode=NRT", dcp_state_name(state));
        return 0;
    }
    uint32_t num, den;
    dcp_slave_resolution(e->slave, &num, &den);
    e->period_ns = (int64_t)((double)num / den * dcp_slave_output_steps(e->slave) * 1e9 + 0.5);
    /* the grid starts now, or at the master's absolute start time (Unix seconds) */
    int64_t start = dcp_now_ns();
    if (start_time > 0) start += start_time * 1000000000LL - dcp_unix_ns();
    e->grid0_ns = start;
    e->tick = 0;
    e->srt_active = 1;
    e->regrid = 1;
    e->srt_stepping = state == DCP_RUNNING;
    log_event(e, "run state=%s mode=SRT period_ns=%lld grid0_ns=%lld", dcp_state_name(state),
              (long long)e->period_ns, (long long)e->grid0_ns);
    return 0;
}

static int op_do_step(void *ctx, uint32_t steps) { return fmu_step(ctx, steps); }

static int op_stop(void *ctx)
{
    emulator *e = ctx;
    e->srt_active = e->srt_stepping = 0;
    if (e->fmu && !e->terminated) {
        e->terminate(e->fmu);
        e->terminated = 1;
    }
    log_event(e, "stopped t=%.9f steps=%llu", e->t, (unsigned long long)e->steps_done);
    return 0;
}

static void op_reset(void *ctx, uint8_t to_state)
{
    emulator *e = ctx;
    e->srt_active = e->srt_stepping = 0;
    free_fmu(e);
    close_data_ports(e);
    for (int i = 0; i < e->n_vars; i++) {
        e->vars[i].value = e->vars[i].start;
        e->vars[i].set = 0;
        e->vars[i].last_set_t = 0;
    }
    log_event(e, "reset to=%s", dcp_state_name(to_state));
}

/* Safe hold: the configured inputs take their hold values now; the model keeps running in
 * real time (SRT), so that a plant's brakes hold it against gravity and buoyancy. */
static int op_error(void *ctx, uint16_t code)
{
    emulator *e = ctx;
    int64_t fired = dcp_slave_watchdog_fired_ns(e->slave);
    log_event(e, "error code=0x%04x name=%s watchdog_fired_ns=%lld", code, dcp_error_name(code),
              (long long)fired);
    for (int i = 0; i < e->n_vars; i++)
        if (e->vars[i].hold) e->vars[i].value = e->vars[i].hold_value;
    int rc = e->in_init_mode ? 0 : push(e, 'i', 1);
    for (int i = 0; i < e->n_vars; i++)
        if (e->vars[i].hold) log_event(e, "hold_applied name=%s value=%.17g", e->vars[i].name, e->vars[i].hold_value);
    log_event(e, "safe_hold t=%.9f", e->t);
    return rc;
}

/* ---- real time ---- */

/* Touch a stack region once so that a tick never faults a stack page in. */
static void prefault_stack(void)
{
    volatile unsigned char buf[256 * 1024];
    for (size_t i = 0; i < sizeof buf; i += 4096) buf[i] = 0;
}

static void realtime_setup(emulator *e)
{
    char what[256] = "";
    size_t n = 0;
    /* the default 50 us slack would be added to every timed wait */
    int slack = prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0) == 0;
    n += (size_t)snprintf(what + n, sizeof what - n, " timerslack=%s", slack ? "1ns" : strerror(errno));
    if (e->mlock) {
        /* MCL_FUTURE only where locking cannot make a later allocation fail */
        struct rlimit rl;
        int unlimited = getrlimit(RLIMIT_MEMLOCK, &rl) == 0 && rl.rlim_cur == RLIM_INFINITY;
        int flags = MCL_CURRENT | (unlimited || geteuid() == 0 ? MCL_FUTURE : 0);
        int ok = mlockall(flags) == 0;
        n += (size_t)snprintf(what + n, sizeof what - n, " mlock=%s", ok ? (flags & MCL_FUTURE ? "all" : "current") : strerror(errno));
        prefault_stack();
    }
    if (e->cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(e->cpu, &set);
        int ok = sched_setaffinity(0, sizeof set, &set) == 0;
        n += (size_t)snprintf(what + n, sizeof what - n, " cpu=%d:%s", e->cpu, ok ? "ok" : strerror(errno));
    }
    if (e->rt_priority > 0) {
        struct sched_param sp = {e->rt_priority};
        int ok = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
        n += (size_t)snprintf(what + n, sizeof what - n, " sched=%s", ok ? "FIFO" : strerror(errno));
        if (ok) n += (size_t)snprintf(what + n, sizeof what - n, ":%d", e->rt_priority);
    } else {
        n += (size_t)snprintf(what + n, sizeof what - n, " sched=OTHER");
    }
    printf("dcp_slave: real time:%s\n", what);
    log_event(e, "realtime%s", what);
}

/* ---- main loop ---- */

static int in_run_superstate(uint8_t st)
{
    return st == DCP_SYNCHRONIZING || st == DCP_SYNCHRONIZED || st == DCP_RUNNING;
}

static void flush_outbox(emulator *e)
{
    uint8_t buf[DCP_MAX_PDU];
    dcp_endpoint to;
    int n;
    while ((n = dcp_slave_pop(e->slave, buf, sizeof buf, &to)) > 0) {
        if (buf[0] == DCP_NTF_STATE_CHANGED && n >= 3) {
            /* NRT stepping (COMPUTING, COMPUTED, SENDING_D and back) is not logged per step */
            uint8_t st = buf[2];
            int stepping = st == DCP_COMPUTING || st == DCP_COMPUTED || st == DCP_SENDING_D ||
                           (e->last_ntf == DCP_SENDING_D && in_run_superstate(st));
            if (!stepping) log_event(e, "state %s", dcp_state_name(st));
            e->last_ntf = st;
        }
        dcp_udp_send(e->fds[0], buf, (size_t)n, to);
    }
}

static int allowed_host(emulator *e, dcp_endpoint from)
{
    uint32_t ip = 0;
    dcp_parse_ipv4(e->master_ip, &ip);
    return from.ip == ip && (!e->master_port || from.port == e->master_port);
}

static void drain(emulator *e)
{
    uint8_t buf[DCP_MAX_PDU + 1];
    for (int i = 0; i < e->n_fds; i++) {
        for (;;) {
            dcp_endpoint from;
            long n = dcp_udp_recv(e->fds[i], buf, sizeof buf, &from, 0);
            if (n <= 0) break;
            if (!allowed_host(e, from)) { e->rejected_hosts++; continue; }
            size_t len = (size_t)n;
            /* an oversized datagram keeps a length above DCP_MAX_PDU, so it is rejected */
            dcp_slave_handle(e->slave, buf, len > sizeof buf ? sizeof buf : len, from, dcp_now_ns());
            flush_outbox(e);
        }
    }
}

static void wait_events(emulator *e, int timeout_ms)
{
    struct pollfd p[MAX_FDS];
    for (int i = 0; i < e->n_fds; i++) { p[i].fd = e->fds[i]; p[i].events = POLLIN; p[i].revents = 0; }
    poll(p, (nfds_t)e->n_fds, timeout_ms);
}

/* Until t_ns: sleep in ppoll() on the sockets and handle every datagram as it comes. */
static void serve_until(emulator *e, int64_t t_ns)
{
    struct pollfd p[MAX_FDS];
    for (;;) {
        int64_t left = t_ns - dcp_now_ns();
        if (left <= 0 || stop_requested) return;
        for (int i = 0; i < e->n_fds; i++) { p[i].fd = e->fds[i]; p[i].events = POLLIN; p[i].revents = 0; }
        struct timespec ts = {(time_t)(left / 1000000000LL), (long)(left % 1000000000LL)};
        if (ppoll(p, (nfds_t)e->n_fds, &ts, NULL) > 0) drain(e);
    }
}

static void srt_tick(emulator *e)
{
    int64_t scheduled = e->grid0_ns + (int64_t)e->tick * e->period_ns;
    int64_t wake_target = scheduled - e->spin_us * 1000;
    if (dcp_now_ns() < wake_target) serve_until(e, wake_target);
    int64_t now;
    while ((now = dcp_now_ns()) < scheduled) {} /* the final spin */
    int64_t late = now - scheduled;
    if (late > e->max_late_ns) e->max_late_ns = late;
    if (late > e->period_ns) e->deadline_misses++;
    drain(e);
    dcp_slave_tick(e->slave, dcp_now_ns());
    flush_outbox(e);
    if (!e->srt_active) return;
    if (e->regrid) { /* STC_run moved the grid: this tick's slot is tick 0 of the new one */
        e->regrid = 0;
        return;
    }
    uint8_t st = dcp_slave_state(e->slave);
    int64_t t0 = dcp_now_ns();
    int stepped = 0;
    if (st == DCP_RUNNING || st == DCP_SYNCHRONIZING || st == DCP_SYNCHRONIZED) {
        dcp_slave_apply_inputs(e->slave);
        if (st == DCP_RUNNING) {
            /* an input that came after this tick waits for the next one: count such steps */
            dcp_slave_counters c;
            dcp_slave_get_counters(e->slave, &c);
            if (c.data_accepted == e->inputs_seen) e->stale_input_ticks++;
            e->inputs_seen = c.data_accepted;
            if (fmu_step(e, dcp_slave_output_steps(e->slave)) != 0) {
                dcp_slave_fail(e->slave, DCP_E_PROTOCOL_ERROR_GENERIC);
                flush_outbox(e);
                return;
            }
            stepped = 1;
        }
        dcp_slave_publish(e->slave, e->tick * dcp_slave_output_steps(e->slave));
        flush_outbox(e);
    } else if (st == DCP_ERRORRESOLVED && e->fmu && !e->in_init_mode && !e->terminated) {
        /* safe hold: the model keeps its real-time step with the hold inputs */
        if (fmu_step(e, dcp_slave_output_steps(e->slave)) == 0) stepped = 1;
    }
    if (e->timing)
        fprintf(e->timing, "%llu,%lld,%lld,%lld,%d\n", (unsigned long long)e->tick,
                (long long)(scheduled - e->grid0_ns), (long long)(now - e->grid0_ns),
                (long long)(dcp_now_ns() - t0), stepped);
    e->tick++;
}

static const char *signal_name(int sig)
{
    switch (sig) {
    case 0: return "";
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    case SIGHUP: return "SIGHUP";
    default: return "other";
    }
}

/* A fault of the slave's own (signal, parent gone): the safe hold first, the master told
 * (NTF_state_changed(ERRORHANDLING)), logged; only a slave with a configured model needs it. */
static void shutdown_safely(emulator *e)
{
    int sig = stop_requested;
    uint8_t st = dcp_slave_state(e->slave);
    e->exit_signal = sig;
    e->state_at_signal = st;
    /* SIGHUP is the parent-death signal (hardware.serve gone), or a hangup: either way the
     * slave has lost whoever runs it */
    log_event(e, "shutdown signal=%s cause=%s state=%s", signal_name(sig),
              sig == SIGHUP ? "parent_gone" : "signal", dcp_state_name(st));
    if (st >= DCP_CONFIGURED && st <= DCP_SENDING_D) {
        dcp_slave_fail(e->slave, DCP_E_PROTOCOL_ERROR_GENERIC);
        flush_outbox(e);
    }
}

static void write_summary(emulator *e)
{
    if (!e->summary_path[0]) return;
    FILE *f = fopen(e->summary_path, "w");
    if (!f) return;
    dcp_slave_counters c;
    dcp_slave_get_counters(e->slave, &c);
    fprintf(f, "{\"state\": \"%s\", \"error\": \"%s\", \"steps\": %llu, \"t\": %.17g, "
               "\"rejected_hosts\": %llu, \"deadline_misses\": %llu, \"max_late_ns\": %lld, "
               "\"stale_input_ticks\": %llu, \"watchdog_fired_ns\": %lld,\n",
            dcp_state_name(dcp_slave_state(e->slave)), dcp_error_name(dcp_slave_error_code(e->slave)),
            (unsigned long long)e->steps_done, e->t, (unsigned long long)e->rejected_hosts,
            (unsigned long long)e->deadline_misses, (long long)e->max_late_ns,
            (unsigned long long)e->stale_input_ticks, (long long)dcp_slave_watchdog_fired_ns(e->slave));
    fprintf(f, " \"exit_signal\": \"%s\", \"state_at_signal\": \"%s\", \"data_window\": %u, "
               "\"authenticated\": %s, \"limit_mode\": \"%s\",\n \"limits\": {",
            signal_name(e->exit_signal), e->exit_signal ? dcp_state_name(e->state_at_signal) : "",
            dcp_slave_data_window(e->slave), e->key_file[0] ? "true" : "false",
            e->limit_refuse ? "refuse" : "clamp");
    int first = 1;
    for (int i = 0; i < e->n_vars; i++) {
        const var *v = &e->vars[i];
        if (v->causality != 'i') continue;
        fprintf(f, "%s\"%s\": {\"clamped\": %llu, \"refused\": %llu, \"rate_limited\": %llu}",
                first ? "" : ", ", v->name, (unsigned long long)v->clamped,
                (unsigned long long)v->refused, (unsigned long long)v->rate_limited);
        first = 0;
    }
    fprintf(f, "},\n \"counters\": {");
    const uint64_t *vals = (const uint64_t *)&c;
    static const char *const names[] = {"rx", "dropped_short", "dropped_oversize", "dropped_type",
        "dropped_not_for_slave", "dropped_receiver", "dropped_foreign", "refused_master", "acks",
        "nacks", "data_accepted", "data_lost", "data_duplicate", "data_out_of_order",
        "data_bad_length", "data_unknown_id", "data_ignored", "data_sent", "tx_overflow",
        "data_out_of_window", "auth_rejected", "auth_replayed"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        fprintf(f, "%s\"%s\": %llu", i ? ", " : "", names[i], (unsigned long long)vals[i]);
    fprintf(f, "}}\n");
    fclose(f);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: dcp_slave CONFIG (written by python3 -m hardware.serve)\n");
        return 2;
    }
    static emulator e;
    read_config(&e, argv[1]);
    if (e.log_path[0] && !(e.log = fopen(e.log_path, "w"))) die("cannot write %s", e.log_path);
    if (e.timing_path[0]) {
        if (!(e.timing = fopen(e.timing_path, "w"))) die("cannot write %s", e.timing_path);
        /* a write(2) every ~20000 ticks instead of every ~100 */
        setvbuf(e.timing, NULL, _IOFBF, 1 << 20);
        fprintf(e.timing, "tick,scheduled_ns,wake_ns,step_ns,stepped\n");
    }
    load_fmu(&e);
    char err[256];
    e.fds[0] = dcp_udp_open(e.bind_ip, e.port, err, sizeof err);
    if (e.fds[0] < 0) die("%s", err);
    e.n_fds = 1;
    dcp_endpoint local;
    dcp_udp_local(e.fds[0], &local);
    e.port = local.port;

    static dcp_var dvars[MAX_VARS];
    for (int i = 0; i < e.n_vars; i++) {
        dvars[i].vr = e.vars[i].dcp_vr;
        dvars[i].type = e.vars[i].dcp_type;
        dvars[i].causality = e.vars[i].causality == 'i' ? DCP_CAUSALITY_INPUT
                           : e.vars[i].causality == 'o' ? DCP_CAUSALITY_OUTPUT : DCP_CAUSALITY_PARAMETER;
    }
    dcp_slave_config cfg;
    memset(&cfg, 0, sizeof cfg);
    memcpy(cfg.uuid, e.uuid, 16);
    cfg.op_modes = e.modes;
    cfg.res_numerator = e.res_num;
    cfg.res_denominator = e.res_den;
    cfg.res_fixed = 1;
    cfg.nrt_min_steps = 1;
    cfg.variable_steps = 1;
    cfg.watchdog_ns = e.watchdog_ms * 1000000LL;
    cfg.data_window = e.data_window;
    cfg.heartbeat_ns = e.heartbeat_ms * 1000000LL;
    if (e.key_file[0] && dcp_auth_load_key(e.key_file, &cfg.auth, err, sizeof err) != 0) die("%s", err);
    cfg.n_vars = (uint32_t)e.n_vars;
    cfg.vars = dvars;
    cfg.ops = (dcp_slave_ops){&e, op_check_prepare, op_prepare, op_configure, op_initialize,
                              op_run, op_do_step, op_stop, op_reset, op_set_value, op_get_value,
                              op_error};
    e.slave = dcp_slave_new(&cfg);
    if (!e.slave) die("out of memory");

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    /* the parent gone (hardware.serve killed): SIGHUP, the same way out as a signal */
    e.parent = getppid();
    prctl(PR_SET_PDEATHSIG, SIGHUP, 0, 0, 0);
    if (getppid() != e.parent) stop_requested = SIGHUP;

    int loopback = (local.ip >> 24) == 127;
    printf("dcp_slave: serving %s as a DCP 1.0 slave on UDP %s:%u (%s), master %s%s%s\n",
           e.instance, e.bind_ip, e.port,
           loopback ? "loopback only; --bind ADDR to listen elsewhere" : "LISTENING ON A NETWORK",
           e.master_ip, e.master_port ? ":" : "", e.master_port ? "" : " (any port)");
    realtime_setup(&e);
    printf("ready port=%u\n", e.port);
    fflush(stdout);
    log_event(&e, "ready port=%u", e.port);

    while (!stop_requested) {
        if (e.srt_active) {
            srt_tick(&e);
        } else {
            wait_events(&e, 1);
            drain(&e);
            dcp_slave_tick(e.slave, dcp_now_ns());
            flush_outbox(&e);
        }
    }
    shutdown_safely(&e);
    write_summary(&e);
    log_event(&e, "exit state=%s", dcp_state_name(dcp_slave_state(e.slave)));
    if (e.timing) fclose(e.timing);
    free_fmu(&e);
    dcp_slave_free(e.slave);
    if (e.log) fclose(e.log);
    return 0;
}
