/* DCP 1.0 PDU encoder/decoder, driven by one layout table per PDU type (section 3.3.7). */
#include "dcp.h"

#include <string.h>

/* Field kinds in wire order; the layout table lists them per type. */
enum {
    F_END = 0, F_SEQ, F_NODE, F_STATE, F_UUID, F_OPMODE, F_MAJOR, F_MINOR, F_TIME, F_STEPS,
    F_NUM, F_DEN, F_DATA_ID, F_PARAM_ID, F_POS, F_VR, F_DTYPE, F_NETINFO, F_LOG_CAT,
    F_LOG_LEVEL, F_LOG_MODE, F_LOG_MAX, F_LOG_TPL, F_EXP_SEQ, F_ERROR, F_SCOPE, F_REST
};

typedef struct {
    uint8_t type_id;
    const char *name;
    uint8_t fields[10];
} layout;

/* F_NETINFO is transport_protocol followed, for UDP/TCP over IPv4, by port and ip_address
 * (section 4.2.1, Tables 133-135); other transports keep their bytes as payload.
 * F_REST is the trailing byte[] (payload, log_arg_val, log_entries). */
static const layout LAYOUTS[] = {
    {DCP_STC_REGISTER, "STC_register",
     {F_SEQ, F_NODE, F_STATE, F_UUID, F_OPMODE, F_MAJOR, F_MINOR}},
    {DCP_STC_DEREGISTER, "STC_deregister", {F_SEQ, F_NODE, F_STATE}},
    {DCP_STC_PREPARE, "STC_prepare", {F_SEQ, F_NODE, F_STATE}},
    {DCP_STC_CONFIGURE, "STC_configure", {F_SEQ, F_NODE, F_STATE}},
    {DCP_STC_INITIALIZE, "STC_initialize", {F_SEQ, F_NODE, F_STATE}},
    {DCP_STC_RUN, "STC_run", {F_SEQ, F_NODE, F_STATE, F_TIME}},
    {DCP_STC_DO_STEP, "STC_do_step", {F_SEQ, F_NODE, F_STATE, F_STEPS}},
    {DCP_STC_SEND_OUTPUTS, "STC_send_outputs", {F_SEQ, F_NODE, F_STATE}},
    {DCP_STC_STOP, "STC_stop", {F_SEQ, F_NODE, F_STATE}},
    {DCP_STC_RESET, "STC_reset", {F_SEQ, F_NODE, F_STATE}},
    {DCP_CFG_TIME_RES, "CFG_time_res", {F_SEQ, F_NODE, F_NUM, F_DEN}},
    {DCP_CFG_STEPS, "CFG_steps", {F_SEQ, F_NODE, F_STEPS, F_DATA_ID}},
    {DCP_CFG_INPUT, "CFG_input", {F_SEQ, F_NODE, F_DATA_ID, F_POS, F_VR, F_DTYPE}},
    {DCP_CFG_OUTPUT, "CFG_output", {F_SEQ, F_NODE, F_DATA_ID, F_POS, F_VR}},
    {DCP_CFG_CLEAR, "CFG_clear", {F_SEQ, F_NODE}},
    {DCP_CFG_TARGET_NETWORK_INFORMATION, "CFG_target_network_information",
     {F_SEQ, F_NODE, F_DATA_ID, F_NETINFO}},
    {DCP_CFG_SOURCE_NETWORK_INFORMATION, "CFG_source_network_information",
     {F_SEQ, F_NODE, F_DATA_ID, F_NETINFO}},
    {DCP_CFG_PARAMETER, "CFG_parameter", {F_SEQ, F_NODE, F_VR, F_DTYPE, F_REST}},
    {DCP_CFG_TUNABLE_PARAMETER, "CFG_tunable_parameter",
     {F_SEQ, F_NODE, F_PARAM_ID, F_POS, F_VR, F_DTYPE}},
    {DCP_CFG_PARAM_NETWORK_INFORMATION, "CFG_param_network_information",
     {F_SEQ, F_NODE, F_PARAM_ID, F_NETINFO}},
    {DCP_CFG_LOGGING, "CFG_logging", {F_SEQ, F_NODE, F_LOG_CAT, F_LOG_LEVEL, F_LOG_MODE}},
    {DCP_CFG_SCOPE, "CFG_scope", {F_SEQ, F_NODE, F_DATA_ID, F_SCOPE}},
    {DCP_INF_STATE, "INF_state", {F_SEQ, F_NODE}},
    {DCP_INF_ERROR, "INF_error", {F_SEQ, F_NODE}},
    {DCP_INF_LOG, "INF_log", {F_SEQ, F_NODE, F_LOG_CAT, F_LOG_MAX}},
    {DCP_RSP_ACK, "RSP_ack", {F_SEQ, F_NODE}},
    {DCP_RSP_NACK, "RSP_nack", {F_SEQ, F_NODE, F_EXP_SEQ, F_ERROR}},
    {DCP_RSP_STATE_ACK, "RSP_state_ack", {F_SEQ, F_NODE, F_STATE}},
    {DCP_RSP_ERROR_ACK, "RSP_error_ack", {F_SEQ, F_NODE, F_ERROR}},
    {DCP_RSP_LOG_ACK, "RSP_log_ack", {F_SEQ, F_NODE, F_REST}},
    {DCP_NTF_STATE_CHANGED, "NTF_state_changed", {F_NODE, F_STATE}},
    {DCP_NTF_LOG, "NTF_log", {F_NODE, F_TIME, F_LOG_TPL, F_REST}},
    {DCP_DAT_INPUT_OUTPUT, "DAT_input_output", {F_SEQ, F_DATA_ID, F_REST}},
    {DCP_DAT_PARAMETER, "DAT_parameter", {F_SEQ, F_PARAM_ID, F_REST}},
};

static const layout *find_layout(uint8_t type_id)
{
    for (size_t i = 0; i < sizeof LAYOUTS / sizeof LAYOUTS[0]; i++)
        if (LAYOUTS[i].type_id == type_id) return &LAYOUTS[i];
    return NULL;
}

static size_t field_size(uint8_t f)
{
    switch (f) {
    case F_NODE: case F_STATE: case F_OPMODE: case F_MAJOR: case F_MINOR: case F_DTYPE:
    case F_LOG_CAT: case F_LOG_LEVEL: case F_LOG_MODE: case F_LOG_MAX: case F_LOG_TPL:
    case F_SCOPE: return 1;
    case F_SEQ: case F_DATA_ID: case F_PARAM_ID: case F_POS: case F_EXP_SEQ: case F_ERROR:
        return 2;
    case F_STEPS: case F_NUM: case F_DEN: return 4;
    case F_TIME: case F_VR: return 8;
    case F_UUID: return 16;
    case F_NETINFO: return 1; /* transport_protocol; the IPv4 part is added when known */
    default: return 0;
    }
}

static int is_ipv4(uint8_t tp) { return tp == DCP_TP_UDP_IPV4 || tp == DCP_TP_TCP_IPV4; }

size_t dcp_min_length(uint8_t type_id)
{
    const layout *l = find_layout(type_id);
    if (!l) return 0;
    size_t n = 1;
    for (const uint8_t *f = l->fields; *f != F_END; f++) n += field_size(*f);
    return n;
}

int dcp_is_variable_length(uint8_t type_id)
{
    const layout *l = find_layout(type_id);
    if (!l) return 0;
    for (const uint8_t *f = l->fields; *f != F_END; f++)
        if (*f == F_REST || *f == F_NETINFO) return 1;
    return 0;
}

const char *dcp_type_name(uint8_t type_id)
{
    const layout *l = find_layout(type_id);
    return l ? l->name : "?";
}

/* Little-endian integer access, independent of the host's byte order. */
static uint64_t get_le(const uint8_t *p, size_t n)
{
    uint64_t v = 0;
    for (size_t i = n; i-- > 0;) v = (v << 8) | p[i];
    return v;
}

static void put_le(uint8_t *p, uint64_t v, size_t n)
{
    for (size_t i = 0; i < n; i++) { p[i] = (uint8_t)(v & 0xFF); v >>= 8; }
}

int dcp_decode(const uint8_t *buf, size_t len, dcp_pdu *out)
{
    if (!out) return DCP_ERR_ARG;
    memset(out, 0, sizeof *out);
    if (!buf || len == 0) return DCP_ERR_EMPTY;
    if (len > DCP_MAX_PDU) return DCP_ERR_TOO_BIG;
    const layout *l = find_layout(buf[0]);
    if (!l) return DCP_ERR_TYPE;
    out->type_id = buf[0];
    size_t at = 1;
    for (const uint8_t *f = l->fields; *f != F_END; f++) {
        size_t n = field_size(*f);
        if (*f == F_REST) {
            out->payload = buf + at;
            out->payload_len = (uint32_t)(len - at);
            at = len;
            break;
        }
        if (len - at < n) return DCP_ERR_SHORT;
        const uint8_t *p = buf + at;
        uint64_t v = n ? get_le(p, n) : 0;
        switch (*f) {
        case F_SEQ: out->seq = (uint16_t)v; break;
        case F_NODE: out->node = (uint8_t)v; break;
        case F_STATE: out->state_id = (uint8_t)v; break;
        case F_UUID: memcpy(out->slave_uuid, p, 16); break;
        case F_OPMODE: out->op_mode = (uint8_t)v; break;
        case F_MAJOR: out->major_version = (uint8_t)v; break;
        case F_MINOR: out->minor_version = (uint8_t)v; break;
        case F_TIME: out->time = (int64_t)v; break;
        case F_STEPS: out->steps = (uint32_t)v; break;
        case F_NUM: out->numerator = (uint32_t)v; break;
        case F_DEN: out->denominator = (uint32_t)v; break;
        case F_DATA_ID: out->data_id = (uint16_t)v; break;
        case F_PARAM_ID: out->param_id = (uint16_t)v; break;
        case F_POS: out->pos = (uint16_t)v; break;
        case F_VR: out->vr = v; break;
        case F_DTYPE: out->source_data_type = (uint8_t)v; break;
        case F_LOG_CAT: out->log_category = (uint8_t)v; break;
        case F_LOG_LEVEL: out->log_level = (uint8_t)v; break;
        case F_LOG_MODE: out->log_mode = (uint8_t)v; break;
        case F_LOG_MAX: out->log_max_num = (uint8_t)v; break;
        case F_LOG_TPL: out->log_template_id = (uint8_t)v; break;
        case F_EXP_SEQ: out->exp_seq_id = (uint16_t)v; break;
        case F_ERROR: out->error_code = (uint16_t)v; break;
        case F_SCOPE: out->scope = (uint8_t)v; break;
        case F_NETINFO:
            out->transport_protocol = (uint8_t)v;
            at += 1;
            if (is_ipv4(out->transport_protocol)) {
                if (len - at < 6) return DCP_ERR_SHORT;
                out->port = (uint16_t)get_le(buf + at, 2);
                out->ip_address = (uint32_t)get_le(buf + at + 2, 4);
                at += 6;
                if (at != len) return DCP_ERR_LENGTH;
            } else {
                out->payload = buf + at;
                out->payload_len = (uint32_t)(len - at);
                at = len;
            }
            n = 0;
            break;
        default: return DCP_ERR_TYPE;
        }
        at += n;
    }
    if (at != len) return DCP_ERR_LENGTH;
    return DCP_OK;
}

int dcp_encode(const dcp_pdu *pdu, uint8_t *buf, size_t cap)
{
    if (!pdu || !buf) return DCP_ERR_ARG;
    const layout *l = find_layout(pdu->type_id);
    if (!l) return DCP_ERR_TYPE;
    /* the total length first, so nothing is written unless all of it fits */
    size_t total = 1;
    for (const uint8_t *f = l->fields; *f != F_END; f++) {
        if (*f == F_REST) total += pdu->payload_len;
        else if (*f == F_NETINFO)
            total += 1 + (is_ipv4(pdu->transport_protocol) ? 6 : pdu->payload_len);
        else total += field_size(*f);
    }
    if (total > DCP_MAX_PDU) return DCP_ERR_TOO_BIG;
    if (total > cap) return DCP_ERR_SPACE;
    if (pdu->payload_len && !pdu->payload) {
        int needs = 0;
        for (const uint8_t *f = l->fields; *f != F_END; f++)
            needs |= (*f == F_REST) || (*f == F_NETINFO && !is_ipv4(pdu->transport_protocol));
        if (needs) return DCP_ERR_ARG;
    }
    buf[0] = pdu->type_id;
    size_t at = 1;
    for (const uint8_t *f = l->fields; *f != F_END; f++) {
        size_t n = field_size(*f);
        uint8_t *p = buf + at;
        switch (*f) {
        case F_SEQ: put_le(p, pdu->seq, 2); break;
        case F_NODE: put_le(p, pdu->node, 1); break;
        case F_STATE: put_le(p, pdu->state_id, 1); break;
        case F_UUID: memcpy(p, pdu->slave_uuid, 16); break;
        case F_OPMODE: put_le(p, pdu->op_mode, 1); break;
        case F_MAJOR: put_le(p, pdu->major_version, 1); break;
        case F_MINOR: put_le(p, pdu->minor_version, 1); break;
        case F_TIME: put_le(p, (uint64_t)pdu->time, 8); break;
        case F_STEPS: put_le(p, pdu->steps, 4); break;
        case F_NUM: put_le(p, pdu->numerator, 4); break;
        case F_DEN: put_le(p, pdu->denominator, 4); break;
        case F_DATA_ID: put_le(p, pdu->data_id, 2); break;
        case F_PARAM_ID: put_le(p, pdu->param_id, 2); break;
        case F_POS: put_le(p, pdu->pos, 2); break;
        case F_VR: put_le(p, pdu->vr, 8); break;
        case F_DTYPE: put_le(p, pdu->source_data_type, 1); break;
        case F_LOG_CAT: put_le(p, pdu->log_category, 1); break;
        case F_LOG_LEVEL: put_le(p, pdu->log_level, 1); break;
        case F_LOG_MODE: put_le(p, pdu->log_mode, 1); break;
        case F_LOG_MAX: put_le(p, pdu->log_max_num, 1); break;
        case F_LOG_TPL: put_le(p, pdu->log_template_id, 1); break;
        case F_EXP_SEQ: put_le(p, pdu->exp_seq_id, 2); break;
        case F_ERROR: put_le(p, pdu->error_code, 2); break;
        case F_SCOPE: put_le(p, pdu->scope, 1); break;
        case F_NETINFO:
            p[0] = pdu->transport_protocol;
            if (is_ipv4(pdu->transport_protocol)) {
                put_le(p + 1, pdu->port, 2);
                put_le(p + 3, pdu->ip_address, 4);
                n = 7;
            } else {
                if (pdu->payload_len) memcpy(p + 1, pdu->payload, pdu->payload_len);
                n = 1 + pdu->payload_len;
            }
            break;
        case F_REST:
            if (pdu->payload_len) memcpy(p, pdu->payload, pdu->payload_len);
            n = pdu->payload_len;
            break;
        default: return DCP_ERR_TYPE;
        }
        at += n;
    }
    return (int)at;
}

const char *dcp_state_name(uint8_t s)
{
    static const char *const names[DCP_N_STATES] = {
        "ALIVE", "CONFIGURATION", "PREPARING", "PREPARED", "CONFIGURING", "CONFIGURED",
        "INITIALIZING", "INITIALIZED", "SENDING_I", "SYNCHRONIZING", "SYNCHRONIZED", "RUNNING",
        "COMPUTING", "COMPUTED", "SENDING_D", "STOPPING", "STOPPED", "ERRORHANDLING",
        "ERRORRESOLVED"};
    return s < DCP_N_STATES ? names[s] : "?";
}

const char *dcp_error_name(uint16_t code)
{
    switch (code) {
    case DCP_E_NONE: return "NONE";
    case DCP_E_PROTOCOL_ERROR_GENERIC: return "PROTOCOL_ERROR_GENERIC";
    case DCP_E_PROTOCOL_ERROR_HEARTBEAT_MISSED: return "PROTOCOL_ERROR_HEARTBEAT_MISSED";
    case DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE:
        return "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE";
    case DCP_E_PROTOCOL_ERROR_PROPERTY_VIOLATED: return "PROTOCOL_ERROR_PROPERTY_VIOLATED";
    case DCP_E_PROTOCOL_ERROR_STATE_TRANSITION_IN_PROGRESS:
        return "PROTOCOL_ERROR_STATE_TRANSITION_IN_PROGRESS";
    case DCP_E_INVALID_LENGTH: return "INVALID_LENGTH";
    case DCP_E_INVALID_LOG_CATEGORY: return "INVALID_LOG_CATEGORY";
    case DCP_E_INVALID_LOG_LEVEL: return "INVALID_LOG_LEVEL";
    case DCP_E_INVALID_LOG_MODE: return "INVALID_LOG_MODE";
    case DCP_E_INVALID_MAJOR_VERSION: return "INVALID_MAJOR_VERSION";
    case DCP_E_INVALID_MINOR_VERSION: return "INVALID_MINOR_VERSION";
    case DCP_E_INVALID_NETWORK_INFORMATION: return "INVALID_NETWORK_INFORMATION";
    case DCP_E_INVALID_OP_MODE: return "INVALID_OP_MODE";
    case DCP_E_INVALID_PAYLOAD: return "INVALID_PAYLOAD";
    case DCP_E_INVALID_SCOPE: return "INVALID_SCOPE";
    case DCP_E_INVALID_SOURCE_DATA_TYPE: return "INVALID_SOURCE_DATA_TYPE";
    case DCP_E_INVALID_START_TIME: return "INVALID_START_TIME";
    case DCP_E_INVALID_STATE_ID: return "INVALID_STATE_ID";
    case DCP_E_INVALID_STEPS: return "INVALID_STEPS";
    case DCP_E_INVALID_TIME_RESOLUTION: return "INVALID_TIME_RESOLUTION";
    case DCP_E_INVALID_TRANSPORT_PROTOCOL: return "INVALID_TRANSPORT_PROTOCOL";
    case DCP_E_INVALID_UUID: return "INVALID_UUID";
    case DCP_E_INVALID_VALUE_REFERENCE: return "INVALID_VALUE_REFERENCE";
    case DCP_E_INVALID_SEQUENCE_ID: return "INVALID_SEQUENCE_ID";
    case DCP_E_INCOMPLETE_CONFIG_GAP_INPUT_POS: return "INCOMPLETE_CONFIG_GAP_INPUT_POS";
    case DCP_E_INCOMPLETE_CONFIG_GAP_OUTPUT_POS: return "INCOMPLETE_CONFIG_GAP_OUTPUT_POS";
    case DCP_E_INCOMPLETE_CONFIG_GAP_TUNABLE_POS: return "INCOMPLETE_CONFIG_GAP_TUNABLE_POS";
    case DCP_E_INCOMPLETE_CONFIG_NW_INFO_INPUT: return "INCOMPLETE_CONFIG_NW_INFO_INPUT";
    case DCP_E_INCOMPLETE_CONFIG_NW_INFO_OUTPUT: return "INCOMPLETE_CONFIG_NW_INFO_OUTPUT";
    case DCP_E_INCOMPLETE_CONFIG_NW_INFO_TUNABLE: return "INCOMPLETE_CONFIG_NW_INFO_TUNABLE";
    case DCP_E_INCOMPLETE_CONFIG_SCOPE: return "INCOMPLETE_CONFIG_SCOPE";
    case DCP_E_INCOMPLETE_CONFIG_STEPS: return "INCOMPLETE_CONFIG_STEPS";
    case DCP_E_INCOMPLETE_CONFIG_TIME_RESOLUTION: return "INCOMPLETE_CONFIG_TIME_RESOLUTION";
    case DCP_E_INCOMPLETE_CONFIGURATION: return "INCOMPLETE_CONFIGURATION";
    case DCP_E_NOT_SUPPORTED_LOG_ON_NOTIFICATION: return "NOT_SUPPORTED_LOG_ON_NOTIFICATION";
    case DCP_E_NOT_SUPPORTED_LOG_ON_REQUEST: return "NOT_SUPPORTED_LOG_ON_REQUEST";
    case DCP_E_NOT_SUPPORTED_VARIABLE_STEPS: return "NOT_SUPPORTED_VARIABLE_STEPS";
    case DCP_E_NOT_SUPPORTED_TRANSPORT_PROTOCOL: return "NOT_SUPPORTED_TRANSPORT_PROTOCOL";
    case DCP_E_NOT_SUPPORTED_PDU: return "NOT_SUPPORTED_PDU";
    case DCP_E_NOT_SUPPORTED_PDU_SIZE: return "NOT_SUPPORTED_PDU_SIZE";
    default: return "?";
    }
}
