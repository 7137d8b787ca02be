/* Part of emulator.c, which includes it once (one translation unit, so the compiled code is that
 * of one file): the DCP state machine's callbacks: values to and from the FMU (with the input limits), prepare, configure, run, step, stop, reset, error. */

/* ---- DCP callbacks ---- */

static var *find(emulator *e, uint64_t vr)
{
    for (int i = 0; i < e->n_vars; i++)
        if (e->vars[i].dcp_vr == vr) return &e->vars[i];
    return NULL;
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
    double x = dcp_native_to_double(type, value);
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
    dcp_double_to_native(type, v->value, value);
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
    /* a new session: ids as the master unwraps them, from the first one it sees */
    e->input_seq = e->applied_seq = e->output_seq = -1;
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
