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
 * The timing CSV (SRT) has per tick: the tick, its scheduled and actual wake time (ns from the
 * grid's start), the step's duration, whether the model stepped, and which input it stepped with:
 * input_seq, the master's data sequence id of it (unwrapped; -1: none taken yet, or the safe
 * hold's values), and input_new, 0 when it is the one the previous stepped tick applied (held);
 * output_seq, the data sequence id (unwrapped) of the outputs it published, -1 none: the HIL
 * FMU's `position` of the step that took them.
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
    /* the master's data sequence id (unwrapped) of the newest input taken, and of the input the
     * previous stepped tick applied: the timing CSV says which input each tick stepped with */
    int64_t input_seq, applied_seq;
    int64_t output_seq;      /* the data sequence id (unwrapped) of the newest outputs sent */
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

#include "emulator_config.h"
#include "emulator_fmu.h"
#include "emulator_callbacks.h"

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
        } else if (buf[0] == DCP_DAT_INPUT_OUTPUT && n >= 5) {
            uint16_t seq = (uint16_t)(buf[1] | buf[2] << 8);
            e->output_seq = e->output_seq < 0 ? seq
                          : e->output_seq + (uint16_t)(seq - (uint16_t)e->output_seq);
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
            int rx = dcp_slave_handle(e->slave, buf, len > sizeof buf ? sizeof buf : len, from,
                                      dcp_now_ns());
            if (rx == DCP_RX_DATA) { /* taken: ids only move forward, by less than 2^15 */
                uint16_t seq = (uint16_t)(buf[1] | buf[2] << 8);
                e->input_seq = e->input_seq < 0 ? seq
                             : e->input_seq + (uint16_t)(seq - (uint16_t)e->input_seq);
            }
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
    int64_t applied = -1, published = -1;
    if (st == DCP_RUNNING || st == DCP_SYNCHRONIZING || st == DCP_SYNCHRONIZED) {
        dcp_slave_apply_inputs(e->slave);
        if (st == DCP_RUNNING) {
            /* an input that came after this tick waits for the next one: count such steps */
            dcp_slave_counters c;
            dcp_slave_get_counters(e->slave, &c);
            if (c.data_accepted == e->inputs_seen) e->stale_input_ticks++;
            e->inputs_seen = c.data_accepted;
            applied = e->input_seq;
            if (fmu_step(e, dcp_slave_output_steps(e->slave)) != 0) {
                dcp_slave_fail(e->slave, DCP_E_PROTOCOL_ERROR_GENERIC);
                flush_outbox(e);
                return;
            }
            stepped = 1;
        }
        int queued = dcp_slave_publish(e->slave, e->tick * dcp_slave_output_steps(e->slave));
        flush_outbox(e);
        if (queued > 0) published = e->output_seq;
    } else if (st == DCP_ERRORRESOLVED && e->fmu && !e->in_init_mode && !e->terminated) {
        /* safe hold: the model keeps its real-time step with the hold inputs */
        if (fmu_step(e, dcp_slave_output_steps(e->slave)) == 0) stepped = 1;
    }
    int input_new = stepped && applied != e->applied_seq;
    if (stepped) e->applied_seq = applied;
    if (e->timing)
        fprintf(e->timing, "%llu,%lld,%lld,%lld,%d,%lld,%d,%lld\n", (unsigned long long)e->tick,
                (long long)(scheduled - e->grid0_ns), (long long)(now - e->grid0_ns),
                (long long)(dcp_now_ns() - t0), stepped, (long long)(stepped ? applied : -1),
                input_new, (long long)published);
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
    e.input_seq = e.applied_seq = e.output_seq = -1;
    if (e.log_path[0] && !(e.log = fopen(e.log_path, "w"))) die("cannot write %s", e.log_path);
    if (e.timing_path[0]) {
        if (!(e.timing = fopen(e.timing_path, "w"))) die("cannot write %s", e.timing_path);
        /* a write(2) every ~20000 ticks instead of every ~100 */
        setvbuf(e.timing, NULL, _IOFBF, 1 << 20);
        fprintf(e.timing, "tick,scheduled_ns,wake_ns,step_ns,stepped,input_seq,input_new,output_seq\n");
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
