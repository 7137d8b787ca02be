/* Part of hil.c, which includes it once (one translation unit, so the compiled code is that
 * of one file): the DCP session with the slave: values to and from the wire, failures reported in one line, bringing the slave up, running it and down, the link summary. */

/* ---- values ---------------------------------------------------------------------------- */

static double slave_value(const Hil *h, const HilSlaveVar *v)
{
    if (v->fmi == 'R') return h->r[v->vr];
    if (v->fmi == 'I') return h->iv[v->vr];
    return h->bv[v->vr] ? 1.0 : 0.0;
}

static void set_slave_value(Hil *h, const HilSlaveVar *v, double x)
{
    if (v->fmi == 'R') h->r[v->vr] = x;
    else if (v->fmi == 'I') h->iv[v->vr] = (int)x;
    else h->bv[v->vr] = x != 0.0;
}

/* One value as `type` into its little-endian wire bytes, and back. */
static void to_wire(uint8_t type, double x, uint8_t *wire)
{
    uint64_t native;  /* room for the widest type, aligned */
    dcp_double_to_native(type, x, &native);
    dcp_value_to_wire(type, &native, wire);
}

static double from_wire(uint8_t type, const uint8_t *wire)
{
    uint64_t native;
    dcp_value_from_wire(type, wire, &native);
    return dcp_native_to_double(type, &native);
}

static uint32_t payload_size(const HilSlaveVar *vars, int n)
{
    uint32_t len = 0;
    for (int k = 0; k < n; k++) len += (uint32_t)dcp_type_size(vars[k].dcp_type);
    return len;
}

/* ---- failures -------------------------------------------------------------------------- */

/* The link is gone for this instance: say why once, in one line naming the link. */
static fmi2Status link_failed(Hil *h, const char *fmt, ...)
{
    char what[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    snprintf(h->error, sizeof h->error, "%s: %s", h->where, what);
    h->failed = 1;
    LOGE(h, "%s", h->error);
    return fmi2Error;
}

static const char *nack_hint(int code)
{
    switch (code) {
    case DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE:
        return " (is it serving another master, or in its safe hold? reset or restart it)";
    case DCP_E_INVALID_UUID:
        return " (the slave is not the one this FMU was built for: rebuild it from the "
               "slave's .dcpx, cosim build hil --dcpx FILE)";
    case DCP_E_INVALID_VALUE_REFERENCE:
    case DCP_E_INVALID_SOURCE_DATA_TYPE:
        return " (its variables differ from the .dcpx this FMU was built from)";
    case DCP_E_INVALID_OP_MODE:
        return " (the slave does not support this dcp_mode)";
    case DCP_E_PROTOCOL_ERROR_GENERIC:
        return " (a slave in the authenticated mode refuses a master without its key: give "
               "this FMU the slave's key file, dcp_key_file)";
    default:
        return "";
    }
}

/* A failure of the link itself: the slave's port closed (a dead slave answers with ICMP port
 * unreachable, unlike a cut link, which is silent), the authenticated mode not agreed, or a
 * socket error. */
static fmi2Status link_io_failed(Hil *h, int rc, const char *what)
{
    if (rc == DCP_LINK_PORT_CLOSED)
        return link_failed(h, "the slave's port is closed (ICMP port unreachable): the slave "
                           "process is not running");
    if (rc == DCP_LINK_AUTH_MISMATCH)
        return link_failed(h, "the authenticated mode does not match during %s: the slave "
                           "answered without a valid MAC or refused ours (give both sides the "
                           "same key file, dcp_key_file here, or neither)", what);
    return link_failed(h, "socket error during %s", what);
}

/* A failed request: no answer, an error state, a socket error, or a refusal (RSP_nack). */
static fmi2Status request_failed(Hil *h, const char *what, int rc, long timeout_us)
{
    if (rc == DCP_LINK_TIMEOUT)
        return link_failed(h, "no answer to %s within %.3g s", what, timeout_us * 1e-6);
    if (rc == DCP_LINK_IO || rc == DCP_LINK_PORT_CLOSED || rc == DCP_LINK_AUTH_MISMATCH)
        return link_io_failed(h, rc, what);
    if (rc == DCP_LINK_SLAVE_ERROR)
        return link_failed(h, "the slave went to %s during %s",
                           dcp_state_name(dcp_link_slave_state(h->link)), what);
    if (rc < 0) return link_failed(h, "%s could not be sent (code %d)", what, rc);
    return link_failed(h, "refused %s: RSP_nack %s%s", what, dcp_error_name((uint16_t)rc),
                       nack_hint(rc));
}

/* ---- the link -------------------------------------------------------------------------- */

/* The local address that routes to ip (connect(2) on a UDP socket sends nothing). */
static int local_address_towards(uint32_t ip, uint16_t port, char out[16])
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) return -1;
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons(port);
    sa.sin_addr.s_addr = htonl(ip);
    socklen_t n = sizeof sa;
    int ok = connect(fd, (struct sockaddr *)&sa, sizeof sa) == 0 &&
             getsockname(fd, (struct sockaddr *)&sa, &n) == 0;
    close(fd);
    if (!ok) return -1;
    dcp_format_ipv4(ntohl(sa.sin_addr.s_addr), out);
    return 0;
}

static int send_inputs(Hil *h)
{
    uint8_t payload[DCP_MAX_PDU];
    uint32_t off = 0;
    for (int k = 0; k < N_SLAVE_IN; k++) {
        to_wire(SLAVE_IN[k].dcp_type, slave_value(h, &SLAVE_IN[k]), payload + off);
        off += (uint32_t)dcp_type_size(SLAVE_IN[k].dcp_type);
    }
    if (!N_SLAVE_IN) return DCP_LINK_OK;
    int rc = dcp_link_send_data(h->link, IN_DATA_ID, payload, off);
    if (rc == DCP_LINK_OK) h->inputs_sent++; /* the link numbers its data PDUs 0, 1, ... */
    return rc;
}

/* The newest output payload into the FMU's output variables. */
static void take_outputs(Hil *h)
{
    uint8_t payload[DCP_MAX_PDU];
    int n = dcp_link_data(h->link, OUT_DATA_ID, payload, sizeof payload, NULL, NULL);
    if (n <= 0) return;
    uint32_t off = 0;
    for (int k = 0; k < N_SLAVE_OUT; k++) {
        set_slave_value(h, &SLAVE_OUT[k], from_wire(SLAVE_OUT[k].dcp_type, payload + off));
        off += (uint32_t)dcp_type_size(SLAVE_OUT[k].dcp_type);
    }
}

static void update_health_outputs(Hil *h)
{
    dcp_link_stats st;
    dcp_link_get_stats(h->link, &st);
    h->iv[I_LINK_LOST] = (int)st.data_lost;
    h->iv[I_LINK_DUPLICATE] = (int)st.data_duplicate;
    h->iv[I_LINK_OUT_OF_ORDER] = (int)st.data_out_of_order;
    h->iv[I_LINK_LATE] = (int)h->late;
    h->iv[I_LINK_MISSED] = (int)h->missed;
}

static int open_steps_log(Hil *h)
{
    const char *prefix = h->sv[S_DCP_LOG];
    if (!prefix || !prefix[0]) return 0;
    char path[4096];
    snprintf(path, sizeof path, "%s.steps.csv", prefix);
    h->steps_log = fopen(path, "w");
    if (!h->steps_log) {
        LOGE(h, "dcp_log: cannot write %s", path);
        return -1;
    }
    /* written out every ~10000 steps, not in the loop's hot path */
    setvbuf(h->steps_log, NULL, _IOFBF, 1 << 20);
    fprintf(h->steps_log, "step,t_s,target,position,sent_ns,returned_ns,due_ns,held,rtt_ns,input_seq\n");
    return 0;
}

static int param_set(const Hil *h, const HilSlaveVar *v)
{
    return v->fmi == 'R' ? h->r_set[v->vr] : v->fmi == 'I' ? h->i_set[v->vr] : h->b_set[v->vr];
}

static const char *slave_var_name(const HilSlaveVar *v)
{
    return v->fmi == 'R' ? REAL_NAMES[v->vr] : v->fmi == 'I' ? INT_NAMES[v->vr] : BOOL_NAMES[v->vr];
}

/* A state change of the slave during which it may do model work; a failure loses the link. */
static fmi2Status transition(Hil *h, uint8_t type, uint8_t state, const char *what)
{
    int rc = dcp_link_transition(h->link, type, 0, 0, state, WORK_TIMEOUT_US);
    return rc ? request_failed(h, what, rc, WORK_TIMEOUT_US) : fmi2OK;
}

/* Register and configure the slave and take its initial outputs (the slave ends CONFIGURED). */
static fmi2Status slave_up(Hil *h)
{
    if (h->failed) return fmi2Error;
    if (h->up) return fmi2OK;
    const char *host = h->sv[S_DCP_HOST];
    int port = h->iv[I_DCP_PORT];
    snprintf(h->where, sizeof h->where, "DCP slave '%s' at %s:%d", HIL_SLAVE_NAME, host, port);
    uint32_t ip;
    if (dcp_parse_ipv4(host, &ip) != 0)
        return link_failed(h, "dcp_host '%s' is not an IPv4 address (a.b.c.d)", host);
    h->mode = h->iv[I_DCP_MODE];
    if (open_steps_log(h) != 0) return fmi2Error;
    char local[16], err[256];
    if (local_address_towards(ip, (uint16_t)port, local) != 0)
        return link_failed(h, "no route to the slave from this machine");
    h->link = dcp_link_new(local, 0, host, (uint16_t)port, 1, err, sizeof err);
    if (!h->link) return link_failed(h, "%s", err);
    const char *key_file = h->sv[S_DCP_KEY_FILE];
    if (key_file && key_file[0] && dcp_link_load_key(h->link, key_file, err, sizeof err) != 0)
        return link_failed(h, "dcp_key_file: %s", err);

    int rc = dcp_link_register(h->link, HIL_UUID, (uint8_t)h->mode, SETUP_TIMEOUT_US);
    if (rc) return request_failed(h, "STC_register", rc, SETUP_TIMEOUT_US * 3);

    uint64_t in_vr[N_SLAVE_IN + 1], out_vr[N_SLAVE_OUT + 1];
    uint8_t in_type[N_SLAVE_IN + 1], out_type[N_SLAVE_OUT + 1];
    for (int k = 0; k < N_SLAVE_IN; k++) {
        in_vr[k] = SLAVE_IN[k].dcp_vr;
        in_type[k] = SLAVE_IN[k].dcp_type;
    }
    for (int k = 0; k < N_SLAVE_OUT; k++) {
        out_vr[k] = SLAVE_OUT[k].dcp_vr;
        out_type[k] = SLAVE_OUT[k].dcp_type;
    }
    dcp_link_io io;
    memset(&io, 0, sizeof io);
    io.in_data_id = IN_DATA_ID;
    io.n_in = N_SLAVE_IN;
    io.in_vr = in_vr;
    io.in_type = in_type;
    io.out_data_id = OUT_DATA_ID;
    io.n_out = N_SLAVE_OUT;
    io.out_vr = out_vr;
    io.out_type = out_type;
    io.res_numerator = HIL_RES_NUM;
    io.res_denominator = HIL_RES_DEN;
    io.steps = h->mode == MODE_SRT ? 1 : 0; /* outputs every tick */
    /* the slave's input port: dcp_data_port when given (inputs still go to dcp_host:dcp_port,
     * e.g. a relay), else the .dcpx's own data port (inputs go there), else the control port */
    if (h->iv[I_DCP_DATA_PORT]) {
        io.slave_data.port = (uint16_t)h->iv[I_DCP_DATA_PORT];
    } else if (HIL_DATA_PORT) {
        io.slave_data.port = HIL_DATA_PORT;
        io.data_to.port = HIL_DATA_PORT;
    } else {
        io.slave_data.port = (uint16_t)port;
    }
    const char *reply = h->sv[S_DCP_REPLY_HOST];
    if (reply && reply[0]) {
        if (dcp_parse_ipv4(reply, &io.reply.ip) != 0)
            return link_failed(h, "dcp_reply_host '%s' is not an IPv4 address (a.b.c.d)", reply);
        io.reply.port = (uint16_t)h->iv[I_DCP_REPLY_PORT];
        if (!io.reply.port) {
            dcp_endpoint me;
            dcp_link_local(h->link, &me);
            io.reply.port = me.port;
        }
    }
    rc = dcp_link_configure(h->link, &io, SETUP_TIMEOUT_US);
    if (rc) return request_failed(h, "the configuration of inputs and outputs (CFG_*)", rc,
                                  SETUP_TIMEOUT_US * 3);
    for (int k = 0; k < N_SLAVE_PARAM; k++) {
        const HilSlaveVar *v = &SLAVE_PARAM[k];
        if (!param_set(h, v)) continue; /* the slave keeps its own start value */
        union { uint8_t u8; uint16_t u16; uint32_t u32; uint64_t u64; int8_t i8; int16_t i16;
                int32_t i32; int64_t i64; float f32; double f64; } native;
        uint8_t wire[8];
        to_wire(v->dcp_type, slave_value(h, v), wire);
        dcp_value_from_wire(v->dcp_type, wire, &native);
        rc = dcp_link_set_parameter(h->link, v->dcp_vr, v->dcp_type, &native, SETUP_TIMEOUT_US);
        if (rc) {
            char what[200];
            snprintf(what, sizeof what, "CFG_parameter %s", slave_var_name(v));
            return request_failed(h, what, rc, SETUP_TIMEOUT_US * 3);
        }
    }
    if (transition(h, DCP_STC_PREPARE, DCP_PREPARED, "STC_prepare") != fmi2OK ||
        transition(h, DCP_STC_CONFIGURE, DCP_CONFIGURED, "STC_configure") != fmi2OK)
        return fmi2Error;
    for (int attempt = 1;; attempt++) {
        if ((rc = send_inputs(h)) != DCP_LINK_OK) return link_io_failed(h, rc, "DAT_input_output");
        if (transition(h, DCP_STC_INITIALIZE, DCP_INITIALIZED, "STC_initialize") != fmi2OK)
            return fmi2Error;
        dcp_link_rx_info info;
        dcp_link_data_info(h->link, OUT_DATA_ID, &info);
        if (transition(h, DCP_STC_SEND_OUTPUTS, DCP_CONFIGURED, "STC_send_outputs") != fmi2OK)
            return fmi2Error;
        rc = dcp_link_wait_data(h->link, OUT_DATA_ID, info.count, SETUP_TIMEOUT_US);
        if (rc == DCP_LINK_OK) break;
        /* the initial outputs were lost: initialize again (CONFIGURED -> INITIALIZING) */
        if (rc != DCP_LINK_TIMEOUT || attempt == INIT_ATTEMPTS)
            return request_failed(h, "the initial outputs (DAT_input_output)", rc,
                                  SETUP_TIMEOUT_US);
    }
    take_outputs(h);
    h->up = 1;
    return fmi2OK;
}

static fmi2Status slave_run(Hil *h)
{
    if (slave_up(h) != fmi2OK) return fmi2Error;
    int rc = send_inputs(h);
    if (rc != DCP_LINK_OK) return link_io_failed(h, rc, "DAT_input_output");
    if (transition(h, DCP_STC_RUN, DCP_SYNCHRONIZED, "STC_run (to SYNCHRONIZED)") != fmi2OK ||
        transition(h, DCP_STC_RUN, DCP_RUNNING, "STC_run (to RUNNING)") != fmi2OK)
        return fmi2Error;
    dcp_link_rx_info info;
    dcp_link_data_info(h->link, OUT_DATA_ID, &info);
    h->run_count = h->seen_count = info.count;
    h->period_ns = (int64_t)((double)HIL_RES_NUM / HIL_RES_DEN * 1e9 + 0.5);
    h->have_target = 0;
    h->last_rx_ns = now_ns();
    h->running = 1;
    return fmi2OK;
}

/* Stop and deregister a slave that is running normally, then take what is still in flight
 * (so that the link's counters hold every datagram that reached this machine). */
static void slave_down(Hil *h)
{
    if (!h->link) return;
    if (h->up && !h->failed) {
        int rc = dcp_link_transition(h->link, DCP_STC_STOP, 0, 0, DCP_STOPPED, WORK_TIMEOUT_US);
        if (rc == DCP_LINK_OK)
            rc = dcp_link_transition(h->link, DCP_STC_DEREGISTER, 0, 0, DCP_ALIVE,
                                     SETUP_TIMEOUT_US);
        if (rc != DCP_LINK_OK)
            fmu_log(&h->log, fmi2Warning, "logStatusWarning", "%s: could not stop and "
                    "deregister the slave (code %d)", h->where, rc);
    }
    int64_t end = now_ns() + 300000000LL;
    while (now_ns() < end && dcp_link_poll(h->link, 20000) > 0) {}
    update_health_outputs(h);
}

static void write_link_summary(Hil *h)
{
    const char *prefix = h->sv[S_DCP_LOG];
    if (!prefix || !prefix[0] || !h->link) return;
    char path[4096];
    snprintf(path, sizeof path, "%s.link.json", prefix);
    FILE *f = fopen(path, "w");
    if (!f) return;
    dcp_link_stats st;
    dcp_link_get_stats(h->link, &st);
    fprintf(f, "{\"slave\": \"%s\", \"where\": \"%s\", \"mode\": \"%s\", \"period_s\": %.17g,\n",
            HIL_SLAVE_NAME, h->where, h->mode == MODE_SRT ? "SRT" : "NRT", h->period_ns * 1e-9);
    fprintf(f, " \"steps\": %llu, \"missed\": %llu, \"late\": %llu, "
               "\"max_consecutive_missed\": %llu, \"longest_gap_s\": %.9g, "
               "\"rtt_samples\": %llu, \"slave_state\": \"%s\",\n",
            (unsigned long long)h->steps, (unsigned long long)h->missed,
            (unsigned long long)h->late, (unsigned long long)h->max_consec_missed,
            h->longest_gap_ns * 1e-9, (unsigned long long)h->rtt_samples,
            dcp_state_name(dcp_link_slave_state(h->link)));
    fprintf(f, " \"error\": ");
    if (h->failed) {
        fputc('"', f);
        for (const char *c = h->error; *c; c++) {
            if (*c == '"' || *c == '\\') fputc('\\', f);
            fputc(*c, f);
        }
        fputc('"', f);
    } else {
        fprintf(f, "null");
    }
    const uint64_t *vals = (const uint64_t *)&st;
    static const char *const names[] = {"rx", "rx_foreign", "rx_invalid", "requests",
        "retransmits", "timeouts", "nacks", "stale_responses", "notifications", "data_sent",
        "data_rx", "data_lost", "data_duplicate", "data_out_of_order", "data_bad", "probes",
        "probes_answered", "probes_lost"};
    fprintf(f, ",\n \"link\": {");
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        fprintf(f, "%s\"%s\": %llu", i ? ", " : "", names[i], (unsigned long long)vals[i]);
    fprintf(f, "}}\n");
    fclose(f);
}

static void link_close(Hil *h)
{
    if (!h->link) return;
    slave_down(h);
    write_link_summary(h);
    if (h->steps_log) fclose(h->steps_log);
    h->steps_log = NULL;
    dcp_link_free(h->link);
    h->link = NULL;
    h->up = h->running = 0;
}
