/* Part of hil.c, which includes it once (one translation unit, so the compiled code is that
 * of one file): the steps: NRT (one request per step) and SRT (the slave's clock paces the run), the real-time clock, round-trip times and deadline accounting. */

/* ---- stepping -------------------------------------------------------------------------- */

static void log_step(Hil *h, double t, int64_t target, int64_t position, int64_t sent,
                     int64_t returned, int64_t due, int held, int64_t rtt)
{
    if (!h->steps_log) return;
    /* input_seq: the data sequence id (unwrapped) of the inputs this step sent, -1 none */
    fprintf(h->steps_log, "%llu,%.9f,%lld,%lld,%lld,%lld,%lld,%d,%lld,%lld\n",
            (unsigned long long)h->steps, t, (long long)target, (long long)position,
            (long long)sent, (long long)returned, (long long)due, held, (long long)rtt,
            N_SLAVE_IN ? (long long)h->inputs_sent - 1 : -1LL);
}

/* A new RTT sample since the last call, or -1. */
static int64_t new_rtt(Hil *h)
{
    int64_t rtt;
    uint64_t n = dcp_link_probe_rtt(h->link, &rtt);
    if (n == h->rtt_samples) return -1;
    h->rtt_samples = n;
    h->r[R_LINK_RTT] = rtt * 1e-9;
    return rtt;
}

static fmi2Status slave_error_state(Hil *h)
{
    uint8_t st = dcp_link_slave_state(h->link);
    return link_failed(h, "the slave reported %s%s", dcp_state_name(st),
                       st == DCP_ERRORRESOLVED ? " (safe hold)" : "");
}

static int in_error_state(const Hil *h)
{
    uint8_t st = dcp_link_slave_state(h->link);
    return st == DCP_ERRORHANDLING || st == DCP_ERRORRESOLVED;
}

static fmi2Status step_nrt(Hil *h, double t, long n)
{
    int64_t sent = now_ns();
    int sent_rc = send_inputs(h);
    if (sent_rc != DCP_LINK_OK) return link_io_failed(h, sent_rc, "DAT_input_output");
    long wait_us = (long)(h->r[R_DCP_WATCHDOG] * 1e6);
    int rc = dcp_link_transition(h->link, DCP_STC_DO_STEP, (uint32_t)n, 0, DCP_COMPUTED, wait_us);
    if (rc) return request_failed(h, "STC_do_step", rc, wait_us);
    h->r[R_LINK_RTT] = (now_ns() - sent) * 1e-9;
    h->rtt_samples++;
    dcp_link_rx_info before, after;
    dcp_link_data_info(h->link, OUT_DATA_ID, &before);
    rc = dcp_link_transition(h->link, DCP_STC_SEND_OUTPUTS, 0, 0, DCP_RUNNING, wait_us);
    if (rc) return request_failed(h, "STC_send_outputs", rc, wait_us);
    dcp_link_data_info(h->link, OUT_DATA_ID, &after);
    int held = after.count == before.count; /* the slave's NTF came, its data PDU did not */
    if (held) {
        h->missed++;
        if (++h->consec_missed > h->max_consec_missed) h->max_consec_missed = h->consec_missed;
    } else {
        take_outputs(h);
        h->consec_missed = 0;
    }
    h->r[R_LINK_LATENESS] = 0.0;
    log_step(h, t, (int64_t)after.count, (int64_t)after.position, sent, now_ns(), -1, held,
             (int64_t)(h->r[R_LINK_RTT] * 1e9));
    return fmi2OK;
}

/* Account for every new output PDU the last poll took: gaps, the grid anchor, lateness. */
static void account_new_data(Hil *h)
{
    dcp_link_rx_info info;
    dcp_link_data_info(h->link, OUT_DATA_ID, &info);
    if (info.count == h->seen_count) return;
    h->seen_count = info.count;
    int64_t gap = info.rx_ns - h->last_rx_ns;
    if (gap > h->longest_gap_ns && h->have_target) h->longest_gap_ns = gap;
    h->last_rx_ns = info.rx_ns;
    int64_t candidate = info.rx_ns - (int64_t)info.position * h->period_ns;
    if (!h->have_target || candidate < h->anchor_ns) h->anchor_ns = candidate;
    if (h->have_target && info.position < h->target) h->late++;
}

static fmi2Status step_srt(Hil *h, double t, long n)
{
    int64_t sent = now_ns();
    int sent_rc = send_inputs(h);
    if (sent_rc != DCP_LINK_OK) return link_io_failed(h, sent_rc, "DAT_input_output");
    int64_t probe_sent;
    int64_t watchdog_ns = (int64_t)(h->r[R_DCP_WATCHDOG] * 1e9);
    if (!dcp_link_probe_pending(h->link, &probe_sent) || sent - probe_sent > watchdog_ns)
        dcp_link_probe(h->link);
    dcp_link_rx_info info;
    if (!h->have_target) {
        /* the first step takes the slave's first output of RUNNING as its first tick */
        for (;;) {
            while (dcp_link_poll(h->link, 0) > 0) {} /* what came since STC_run, first */
            dcp_link_data_info(h->link, OUT_DATA_ID, &info);
            if (info.count > h->run_count) break;
            if (in_error_state(h)) return slave_error_state(h);
            int64_t left = h->last_rx_ns + watchdog_ns - now_ns();
            if (left <= 0)
                return link_failed(h, "no outputs from the slave within %.0f ms after STC_run "
                                   "(link watchdog dcp_watchdog)", watchdog_ns * 1e-6);
            int got = dcp_link_poll(h->link, (long)(left / 1000) + 1);
            if (got < 0) return link_io_failed(h, got, "the first outputs");
        }
        h->seen_count = info.count;
        h->last_rx_ns = info.rx_ns;
        h->anchor_ns = info.rx_ns - (int64_t)info.position * h->period_ns;
        h->target = info.position + (uint64_t)n - 1;
        h->have_target = 1;
    } else {
        h->target += (uint64_t)n;
        h->anchor_ns += n * h->period_ns / 1000; /* the leaky minimum (see the top) */
    }
    int64_t timeout_ns = (int64_t)(h->r[R_DCP_STEP_TIMEOUT] * 1e9);
    int held = 0;
    int64_t due;
    for (;;) {
        /* one datagram at a time, so that each output PDU is accounted for */
        int got;
        while ((got = dcp_link_poll(h->link, 0)) > 0) account_new_data(h);
        if (got < 0) return link_io_failed(h, got, "the step's outputs");
        if (in_error_state(h)) return slave_error_state(h);
        dcp_link_data_info(h->link, OUT_DATA_ID, &info);
        due = h->anchor_ns + (int64_t)h->target * h->period_ns;
        if (info.position >= h->target) break;
        int64_t now = now_ns();
        if (now - h->last_rx_ns > watchdog_ns)
            return link_failed(h, "no data from the slave for %.0f ms (link watchdog "
                               "dcp_watchdog = %.0f ms)", (now - h->last_rx_ns) * 1e-6,
                               watchdog_ns * 1e-6);
        int64_t until = due + timeout_ns;
        if (now >= until) { held = 1; break; }
        if (h->last_rx_ns + watchdog_ns < until) until = h->last_rx_ns + watchdog_ns + 1000;
        got = dcp_link_poll(h->link, (long)((until - now) / 1000) + 1);
        if (got < 0) return link_io_failed(h, got, "the step's outputs");
        if (got > 0) account_new_data(h);
    }
    int64_t returned = now_ns();
    if (held) {
        h->missed++;
        if (++h->consec_missed > h->max_consec_missed) h->max_consec_missed = h->consec_missed;
        long limit = h->iv[I_DCP_MAX_MISSED];
        if (limit > 0 && h->consec_missed > (uint64_t)limit)
            return link_failed(h, "%llu steps in a row without the slave's outputs (dcp_max_missed "
                               "= %ld)", (unsigned long long)h->consec_missed, limit);
    } else {
        take_outputs(h);
        h->consec_missed = 0;
    }
    h->r[R_LINK_LATENESS] = (returned - due) * 1e-9;
    log_step(h, t, (int64_t)h->target, held ? -1 : (int64_t)info.position, sent, returned, due,
             held, new_rtt(h));
    return fmi2OK;
}
