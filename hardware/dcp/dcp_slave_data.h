/* Part of dcp_slave.c, which includes it once (one translation unit, so the compiled code is that
 * of one file): the data exchange: inputs applied, outputs published, data PDUs received. */

/* ---- data exchange ---- */

int dcp_slave_apply_inputs(dcp_slave *s)
{
    int applied = 0;
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (!st->used || !st->n_in || !st->have_latest || !scope_active(st, s->state)) continue;
        for (uint16_t k = 0; k < st->n_in; k++) {
            const entry *e = &st->in[k];
            uint64_t wire_val = 0, var_val = 0;
            dcp_value_from_wire(e->wire_type, st->latest + e->offset, &wire_val);
            if (dcp_convert(e->wire_type, &wire_val, e->var_type, &var_val) != 0) continue;
            if (s->cfg.ops.set_value) s->cfg.ops.set_value(s->cfg.ops.ctx, e->vr, e->var_type, &var_val);
        }
        applied++;
    }
    return applied;
}

static int send_outputs(dcp_slave *s, int only_due, uint64_t tick)
{
    int queued = 0;
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (!st->used || !st->n_out || !st->n_targets || !scope_active(st, s->state)) continue;
        if (only_due && tick % (st->steps ? st->steps : 1) != 0) continue;
        uint8_t payload[DCP_MAX_PDU];
        for (uint16_t k = 0; k < st->n_out; k++) {
            const entry *e = &st->out[k];
            uint64_t v = 0;
            if (s->cfg.ops.get_value) s->cfg.ops.get_value(s->cfg.ops.ctx, e->vr, e->var_type, &v);
            dcp_value_to_wire(e->var_type, &v, payload + e->offset);
        }
        dcp_pdu p;
        memset(&p, 0, sizeof p);
        p.type_id = DCP_DAT_INPUT_OUTPUT;
        p.seq = st->out_seq++;
        p.data_id = st->data_id;
        p.payload = payload;
        p.payload_len = st->out_size;
        for (uint8_t t = 0; t < st->n_targets; t++) {
            enqueue(s, &p, st->target[t]);
            s->c.data_sent++;
            queued++;
        }
    }
    return queued;
}

int dcp_slave_publish(dcp_slave *s, uint64_t tick)
{
    if (s->op_mode == DCP_OPMODE_NRT || !in_run(s->state)) return 0;
    return send_outputs(s, 1, tick);
}

static int handle_data(dcp_slave *s, const uint8_t *buf, size_t len, dcp_endpoint from,
                       int64_t now_ns)
{
    if (!s->registered || !ep_equal(from, s->master)) {
        s->c.dropped_foreign++;
        return DCP_RX_DROP_FOREIGN;
    }
    if (buf[0] != DCP_DAT_INPUT_OUTPUT) { /* DAT_parameter: no tunable parameters here */
        s->c.data_unknown_id++;
        return DCP_RX_DROP_DATA;
    }
    if (len < 5) { s->c.data_bad_length++; return DCP_RX_DROP_DATA; }
    uint16_t seq = le16(buf + 1), data_id = le16(buf + 3);
    stream *st = find_stream(s, data_id);
    if (!st || !st->n_in || s->state < DCP_PREPARED) {
        s->c.data_unknown_id++;
        return DCP_RX_DROP_DATA;
    }
    int16_t ahead = st->have_seq ? (int16_t)(uint16_t)(seq - st->last_seq) : 1;
    if (ahead == 0) { s->c.data_duplicate++; return DCP_RX_DROP_DATA; }
    if (ahead < 0) { s->c.data_out_of_order++; return DCP_RX_DROP_DATA; }
    /* a jump beyond the window is not the master's stream: dropped, the newest id kept */
    if ((uint32_t)ahead > dcp_slave_data_window(s)) { s->c.data_out_of_window++; return DCP_RX_DROP_DATA; }
    if (len - 5 != st->in_size) { s->c.data_bad_length++; return DCP_RX_DROP_DATA; }
    /* Table 63: considered from CONFIGURED to SENDING_D; later states ignore data (key 4) */
    if (s->state < DCP_CONFIGURED || s->state > DCP_SENDING_D || !scope_active(st, s->state)) {
        s->c.data_ignored++;
        return DCP_RX_DROP_DATA;
    }
    memcpy(st->latest, buf + 5, st->in_size);
    st->latest_len = st->in_size;
    st->have_latest = 1;
    st->have_seq = 1;
    st->last_seq = seq;
    s->c.data_lost += (uint64_t)(ahead - 1);
    s->c.data_accepted++;
    s->last_input_ns = now_ns;
    if (s->cfg.max_consec_missed && (uint32_t)(ahead - 1) > s->cfg.max_consec_missed)
        enter_error(s, DCP_E_PROTOCOL_ERROR_PROPERTY_VIOLATED);
    return DCP_RX_DATA;
}
