/* Part of dcp_slave.c, which includes it once (one translation unit, so the compiled code is that
 * of one file): the requests: the checks of STC_prepare and the payload layouts, the semantics of each request, the authenticated mode. */

/* ---- the checks of STC_prepare (Table 112) and the payload layouts ---- */

static uint16_t layout_entries(entry *e, uint16_t n, uint32_t *size)
{
    uint32_t at = 0;
    for (uint16_t k = 0; k < n; k++) {
        if (!e[k].set) return 1;
        e[k].offset = at;
        at += (uint32_t)dcp_type_size(e[k].wire_type);
    }
    *size = at;
    return 0;
}

static uint16_t check_prepare(dcp_slave *s)
{
    int rt = s->op_mode != DCP_OPMODE_NRT;
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (st->used && layout_entries(st->in, st->n_in, &st->in_size))
            return DCP_E_INCOMPLETE_CONFIG_GAP_INPUT_POS;
    }
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (st->used && layout_entries(st->out, st->n_out, &st->out_size))
            return DCP_E_INCOMPLETE_CONFIG_GAP_OUTPUT_POS;
    }
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used && s->streams[i].n_in && !s->streams[i].has_source)
            return DCP_E_INCOMPLETE_CONFIG_NW_INFO_INPUT;
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used && s->streams[i].n_out && !s->streams[i].n_targets)
            return DCP_E_INCOMPLETE_CONFIG_NW_INFO_OUTPUT;
    if (rt)
        for (int i = 0; i < MAX_STREAMS; i++)
            if (s->streams[i].used && s->streams[i].n_out && !s->streams[i].steps)
                return DCP_E_INCOMPLETE_CONFIG_STEPS;
    if (!s->res_num || !s->res_den) return DCP_E_INCOMPLETE_CONFIG_TIME_RESOLUTION;
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used && (s->streams[i].n_in || s->streams[i].n_out) &&
            !s->streams[i].has_scope)
            return DCP_E_INCOMPLETE_CONFIG_SCOPE;
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used &&
            (5 + s->streams[i].in_size > DCP_MAX_PDU || 5 + s->streams[i].out_size > DCP_MAX_PDU))
            return DCP_E_NOT_SUPPORTED_PDU_SIZE;
    if (s->cfg.ops.check_prepare) return s->cfg.ops.check_prepare(s->cfg.ops.ctx, s);
    return DCP_E_NONE;
}

/* ---- semantics of each request (after the generic checks of Table 107) ---- */

static uint16_t configure_request(dcp_slave *s, const dcp_pdu *p)
{
    switch (p->type_id) {
    case DCP_CFG_TIME_RES:
        if (!p->numerator || !p->denominator) return DCP_E_INVALID_TIME_RESOLUTION;
        if (s->cfg.res_fixed && (uint64_t)p->numerator * s->cfg.res_denominator !=
                                    (uint64_t)s->cfg.res_numerator * p->denominator)
            return DCP_E_INVALID_TIME_RESOLUTION;
        s->res_num = p->numerator;
        s->res_den = p->denominator;
        return 0;
    case DCP_CFG_STEPS: {
        if (!p->steps) return DCP_E_INVALID_STEPS;
        stream *st = get_stream(s, p->data_id);
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        st->steps = p->steps;
        return 0;
    }
    case DCP_CFG_INPUT: {
        const dcp_var *v = find_var(s, p->vr, DCP_CAUSALITY_INPUT);
        if (!v) return DCP_E_INVALID_VALUE_REFERENCE;
        if (!dcp_type_size(p->source_data_type) ||
            !dcp_conversion_allowed(p->source_data_type, v->type))
            return DCP_E_INVALID_SOURCE_DATA_TYPE;
        stream *st = p->pos < MAX_ENTRIES ? get_stream(s, p->data_id) : NULL;
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        entry *e = &st->in[p->pos];
        e->set = 1;
        e->vr = p->vr;
        e->wire_type = p->source_data_type;
        e->var_type = v->type;
        if (p->pos >= st->n_in) st->n_in = (uint16_t)(p->pos + 1);
        return 0;
    }
    case DCP_CFG_OUTPUT: {
        const dcp_var *v = find_var(s, p->vr, DCP_CAUSALITY_OUTPUT);
        if (!v || !dcp_type_size(v->type)) return DCP_E_INVALID_VALUE_REFERENCE;
        stream *st = p->pos < MAX_ENTRIES ? get_stream(s, p->data_id) : NULL;
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        entry *e = &st->out[p->pos];
        e->set = 1;
        e->vr = p->vr;
        e->wire_type = v->type;
        e->var_type = v->type;
        if (p->pos >= st->n_out) st->n_out = (uint16_t)(p->pos + 1);
        return 0;
    }
    case DCP_CFG_CLEAR:
        clear_configuration(s);
        return 0;
    case DCP_CFG_TARGET_NETWORK_INFORMATION:
    case DCP_CFG_SOURCE_NETWORK_INFORMATION: {
        if (p->transport_protocol != DCP_TP_UDP_IPV4) return DCP_E_INVALID_TRANSPORT_PROTOCOL;
        int target = p->type_id == DCP_CFG_TARGET_NETWORK_INFORMATION;
        if (!p->port || (target && !p->ip_address)) return DCP_E_INVALID_NETWORK_INFORMATION;
        stream *st = get_stream(s, p->data_id);
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        dcp_endpoint ep = {p->ip_address, p->port};
        if (!target) {
            st->source = ep;
            st->has_source = 1;
            return 0;
        }
        for (uint8_t t = 0; t < st->n_targets; t++)
            if (ep_equal(st->target[t], ep)) return 0;
        if (st->n_targets >= MAX_TARGETS) return DCP_E_INVALID_NETWORK_INFORMATION;
        st->target[st->n_targets++] = ep;
        return 0;
    }
    case DCP_CFG_PARAMETER: {
        const dcp_var *v = find_var(s, p->vr, DCP_CAUSALITY_PARAMETER);
        if (!v) return DCP_E_INVALID_VALUE_REFERENCE;
        if (!dcp_type_size(p->source_data_type) || !dcp_type_size(v->type) ||
            !dcp_conversion_allowed(p->source_data_type, v->type))
            return DCP_E_INVALID_SOURCE_DATA_TYPE;
        if (p->payload_len != dcp_type_size(p->source_data_type)) return DCP_E_INVALID_PAYLOAD;
        uint64_t wire_val = 0, var_val = 0;
        dcp_value_from_wire(p->source_data_type, p->payload, &wire_val);
        dcp_convert(p->source_data_type, &wire_val, v->type, &var_val);
        if (s->cfg.ops.set_value &&
            s->cfg.ops.set_value(s->cfg.ops.ctx, v->vr, v->type, &var_val) != 0)
            return DCP_E_INVALID_PAYLOAD;
        return 0;
    }
    case DCP_CFG_SCOPE: {
        if (p->scope > DCP_SCOPE_RUN) return DCP_E_INVALID_SCOPE;
        stream *st = get_stream(s, p->data_id);
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        st->scope = p->scope;
        st->has_scope = 1;
        return 0;
    }
    default:
        return DCP_E_NOT_SUPPORTED_PDU;
    }
}

static int handle_register(dcp_slave *s, const dcp_pdu *p, dcp_endpoint from)
{
    uint16_t code = 0;
    if (p->state_id != s->state) code = DCP_E_INVALID_STATE_ID;
    else if (memcmp(p->slave_uuid, s->cfg.uuid, 16) != 0) code = DCP_E_INVALID_UUID;
    else if (p->op_mode > DCP_OPMODE_NRT || !((s->cfg.op_modes >> p->op_mode) & 1u))
        code = DCP_E_INVALID_OP_MODE;
    else if (p->major_version != 1) code = DCP_E_INVALID_MAJOR_VERSION;
    else if (p->minor_version != 0) code = DCP_E_INVALID_MINOR_VERSION;
    if (code) {
        send_nack(s, p->seq, p->node, code, from);
        return DCP_RX_NACK;
    }
    s->registered = 1;
    s->master = from;
    s->slave_id = p->node;
    s->last_seq = p->seq;
    s->op_mode = p->op_mode;
    clear_configuration(s);
    send_ack(s, p->seq);
    set_state(s, DCP_CONFIGURATION);
    return DCP_RX_OK;
}

static void handle_transition(dcp_slave *s, const dcp_pdu *p, int64_t now_ns)
{
    const dcp_slave_ops *o = &s->cfg.ops;
    switch (p->type_id) {
    case DCP_STC_DEREGISTER:
        send_ack(s, p->seq);
        set_state(s, DCP_ALIVE);
        clear_configuration(s);
        if (o->reset) o->reset(o->ctx, DCP_ALIVE);
        s->registered = 0;
        s->slave_id = 0;
        memset(&s->master, 0, sizeof s->master);
        new_session(s);
        break;
    case DCP_STC_PREPARE:
        send_ack(s, p->seq);
        set_state(s, DCP_PREPARING);
        if (host_ok(s, o->prepare ? o->prepare(o->ctx) : 0)) set_state(s, DCP_PREPARED);
        break;
    case DCP_STC_CONFIGURE:
        send_ack(s, p->seq);
        set_state(s, DCP_CONFIGURING);
        if (host_ok(s, o->configure ? o->configure(o->ctx) : 0)) set_state(s, DCP_CONFIGURED);
        break;
    case DCP_STC_INITIALIZE:
        send_ack(s, p->seq);
        set_state(s, DCP_INITIALIZING);
        dcp_slave_apply_inputs(s);
        if (host_ok(s, o->initialize ? o->initialize(o->ctx) : 0)) set_state(s, DCP_INITIALIZED);
        break;
    case DCP_STC_SEND_OUTPUTS:
        send_ack(s, p->seq);
        if (s->state == DCP_INITIALIZED) {
            set_state(s, DCP_SENDING_I);
            send_outputs(s, 0, 0);
            set_state(s, DCP_CONFIGURED);
        } else {
            set_state(s, DCP_SENDING_D);
            send_outputs(s, 0, 0);
            set_state(s, s->run_state);
        }
        break;
    case DCP_STC_RUN:
        send_ack(s, p->seq);
        if (s->state == DCP_CONFIGURED) {
            set_state(s, DCP_SYNCHRONIZING);
            if (!host_ok(s, o->run ? o->run(o->ctx, p->time, DCP_SYNCHRONIZING) : 0)) break;
            /* SIG_synchronized: a served model has no initial transient to wait for */
            set_state(s, DCP_SYNCHRONIZED);
        } else {
            set_state(s, DCP_RUNNING);
            s->wd_armed = s->cfg.watchdog_ns > 0;
            /* the watchdog counts from the run's start: no input is due before it */
            int64_t until_start = p->time > 0 ? p->time * 1000000000LL - unix_now_ns(s) : 0;
            s->last_input_ns = now_ns + (until_start > 0 ? until_start : 0);
            host_ok(s, o->run ? o->run(o->ctx, p->time, DCP_RUNNING) : 0);
        }
        break;
    case DCP_STC_DO_STEP:
        send_ack(s, p->seq);
        s->run_state = s->state;
        s->prev_steps = p->steps;
        set_state(s, DCP_COMPUTING);
        dcp_slave_apply_inputs(s);
        if (host_ok(s, o->do_step ? o->do_step(o->ctx, p->steps) : 0)) set_state(s, DCP_COMPUTED);
        break;
    case DCP_STC_STOP:
        send_ack(s, p->seq);
        s->wd_armed = 0;
        s->hb_armed = 0;
        set_state(s, DCP_STOPPING);
        if (host_ok(s, o->stop ? o->stop(o->ctx) : 0)) set_state(s, DCP_STOPPED);
        break;
    case DCP_STC_RESET:
        send_ack(s, p->seq);
        clear_configuration(s);
        if (o->reset) o->reset(o->ctx, DCP_CONFIGURATION);
        set_state(s, DCP_CONFIGURATION);
        break;
    default:
        break;
    }
}

/* Semantic checks of a state change request (Tables 111-119), before it is acknowledged. */
static uint16_t check_transition(dcp_slave *s, const dcp_pdu *p)
{
    if (p->state_id != s->state) return DCP_E_INVALID_STATE_ID;
    switch (p->type_id) {
    case DCP_STC_PREPARE: return check_prepare(s);
    case DCP_STC_RUN:
        if (s->op_mode != DCP_OPMODE_NRT && p->time != 0 && p->time < unix_now(s))
            return DCP_E_INVALID_START_TIME;
        return 0;
    case DCP_STC_DO_STEP:
        if (!p->steps || (s->cfg.nrt_min_steps && p->steps < s->cfg.nrt_min_steps) ||
            (s->cfg.nrt_max_steps && p->steps > s->cfg.nrt_max_steps))
            return DCP_E_INVALID_STEPS;
        if (!s->cfg.variable_steps && s->prev_steps && p->steps != s->prev_steps)
            return DCP_E_NOT_SUPPORTED_VARIABLE_STEPS;
        return 0;
    default: return 0;
    }
}

/* Authenticated mode, before anything else: a datagram without the key's tag is dropped
 * (a master without the key, in ALIVE, gets one plain RSP_nack so that it can say why), one
 * of an old session or with a counter taken before is a replay. Strips the trailer. */
static int check_auth(dcp_slave *s, const uint8_t *buf, size_t *len, dcp_endpoint from)
{
    size_t n;
    uint64_t session, counter;
    if (dcp_auth_open(&s->cfg.auth, DCP_AUTH_TO_SLAVE, buf, *len, &n, &session, &counter) != 0) {
        s->c.auth_rejected++;
        if (!s->registered && *len >= 4 && buf[3] != 0 &&
            (buf[0] == DCP_STC_REGISTER || buf[0] == DCP_INF_STATE)) {
            dcp_pdu p;
            memset(&p, 0, sizeof p);
            p.type_id = DCP_RSP_NACK;
            p.seq = le16(buf + 1);
            p.node = buf[3];
            p.error_code = DCP_E_PROTOCOL_ERROR_GENERIC;
            enqueue_pdu(s, &p, from, 1);
            s->c.nacks++;
        }
        return DCP_RX_DROP_AUTH;
    }
    /* session 0: the master does not know ours yet; only INF_state (no effect) may ask */
    int hello = session == 0 && n >= 1 && buf[0] == DCP_INF_STATE;
    if (!hello && (session != s->session || !dcp_auth_fresh(&s->rx_window, counter))) {
        s->c.auth_replayed++;
        return DCP_RX_DROP_AUTH;
    }
    *len = n;
    return 0;
}

int dcp_slave_handle(dcp_slave *s, const uint8_t *buf, size_t len, dcp_endpoint from,
                     int64_t now_ns)
{
    s->c.rx++;
    if (!buf || len == 0) { s->c.dropped_short++; return DCP_RX_DROP_SHORT; }
    if (len > DCP_MAX_PDU + (s->cfg.auth.enabled ? DCP_AUTH_TRAILER : 0)) {
        s->c.dropped_oversize++;
        return DCP_RX_DROP_OVERSIZE;
    }
    if (s->cfg.auth.enabled && check_auth(s, buf, &len, from) != 0) return DCP_RX_DROP_AUTH;
    uint8_t type = buf[0];
    if (!dcp_min_length(type)) { s->c.dropped_type++; return DCP_RX_DROP_TYPE; }
    if (type >= 0xB0 && type <= 0xEF) { s->c.dropped_not_for_slave++; return DCP_RX_DROP_NOT_FOR_SLAVE; }
    if (type >= 0xF0) return handle_data(s, buf, len, from, now_ns);

    /* a request: type_id, pdu_seq_id, receiver are its first four bytes */
    if (len < 4) { s->c.dropped_short++; return DCP_RX_DROP_SHORT; }
    uint16_t seq = le16(buf + 1);
    uint8_t receiver = buf[3];
    if (s->registered && !ep_equal(from, s->master)) {
        if (type == DCP_STC_REGISTER) { /* a second master: refused until deregistered */
            s->c.refused_master++;
            /* signed with the id it addressed, not the owner's: nothing of the owner's session */
            send_nack(s, seq, receiver, DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE, from);
            return DCP_RX_REFUSED_MASTER;
        }
        s->c.dropped_foreign++;
        return DCP_RX_DROP_FOREIGN;
    }
    /* 1: receiver (drop) */
    if (s->registered ? receiver != s->slave_id : receiver == 0) {
        s->c.dropped_receiver++;
        return DCP_RX_DROP_RECEIVER;
    }
    /* in ALIVE nobody owns the slave yet: answers go to the requester, signed with the id
     * it addressed (as RSP_state_ack does, section 3.3.7.28) */
    uint8_t sender = s->registered ? s->slave_id : receiver;
    /* 2: sequence id (registered only: STC_register defines the first one) */
    if (s->registered) {
        if ((uint16_t)(seq - s->last_seq) != 1) {
            send_nack(s, seq, sender, DCP_E_INVALID_SEQUENCE_ID, from);
            return DCP_RX_NACK;
        }
        s->last_seq = seq;
    }
    /* 3: support */
    if (!request_supported(type)) {
        send_nack(s, seq, sender, DCP_E_NOT_SUPPORTED_PDU, from);
        return DCP_RX_NACK;
    }
    /* 4: length */
    dcp_pdu p;
    int rc = dcp_decode(buf, len, &p);
    if (rc != DCP_OK) {
        send_nack(s, seq, sender, DCP_E_INVALID_LENGTH, from);
        return DCP_RX_NACK;
    }
    /* 5: state */
    if (!request_allowed(s, type)) {
        send_nack(s, seq, sender, DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE, from);
        return DCP_RX_NACK;
    }
    /* 6: semantics */
    if (type == DCP_STC_REGISTER) return handle_register(s, &p, from);
    if (type == DCP_INF_STATE && s->registered && s->cfg.heartbeat_ns > 0 &&
        s->state >= DCP_RUNNING && s->state <= DCP_SENDING_D) {
        s->hb_armed = 1; /* the master's heartbeat */
        s->last_heartbeat_ns = now_ns;
    }
    if (type == DCP_INF_STATE || type == DCP_INF_ERROR) {
        dcp_pdu r;
        memset(&r, 0, sizeof r);
        r.type_id = type == DCP_INF_STATE ? DCP_RSP_STATE_ACK : DCP_RSP_ERROR_ACK;
        r.seq = seq;
        r.node = sender;
        r.state_id = s->state;
        r.error_code = s->error_code;
        enqueue(s, &r, from);
        s->c.acks++;
        return DCP_RX_OK;
    }
    uint16_t code = type < 0x20 ? check_transition(s, &p) : configure_request(s, &p);
    if (code) {
        send_nack(s, seq, sender, code, from);
        return DCP_RX_NACK;
    }
    if (type < 0x20) handle_transition(s, &p, now_ns);
    else send_ack(s, seq);
    return DCP_RX_OK;
}
