/* DCP 1.0 (Distributed Co-Simulation Protocol, Modelica Association) wire format.
 *
 * Every PDU of section 3.3.7 is encoded and decoded byte-exactly: little-endian fields at the
 * positions of the specification's tables, no length prefix on UDP (the datagram is the PDU).
 * The decoder never reads outside [buf, buf+len) and the encoder never writes past `cap`;
 * any malformed input gives a negative DCP_ERR_* code instead.
 */
#ifndef DCP_H
#define DCP_H

#include <stddef.h>
#include <stdint.h>

/* Largest PDU accepted or produced: one UDP/IPv4 datagram on an Ethernet MTU of 1500 bytes
 * without IP fragmentation (1500 - 20 IPv4 - 8 UDP). The .dcpx states it as maxPduSize. */
#define DCP_MAX_PDU 1472

/* PDU type identifiers (section 3.3.5, Table 62). */
enum {
    DCP_STC_REGISTER = 0x01, DCP_STC_DEREGISTER = 0x02, DCP_STC_PREPARE = 0x03,
    DCP_STC_CONFIGURE = 0x04, DCP_STC_INITIALIZE = 0x05, DCP_STC_RUN = 0x06,
    DCP_STC_DO_STEP = 0x07, DCP_STC_SEND_OUTPUTS = 0x08, DCP_STC_STOP = 0x09,
    DCP_STC_RESET = 0x0A,
    DCP_CFG_TIME_RES = 0x20, DCP_CFG_STEPS = 0x21, DCP_CFG_INPUT = 0x22, DCP_CFG_OUTPUT = 0x23,
    DCP_CFG_CLEAR = 0x24, DCP_CFG_TARGET_NETWORK_INFORMATION = 0x25,
    DCP_CFG_SOURCE_NETWORK_INFORMATION = 0x26, DCP_CFG_PARAMETER = 0x27,
    DCP_CFG_TUNABLE_PARAMETER = 0x28, DCP_CFG_PARAM_NETWORK_INFORMATION = 0x29,
    DCP_CFG_LOGGING = 0x2A, DCP_CFG_SCOPE = 0x2B,
    DCP_INF_STATE = 0x80, DCP_INF_ERROR = 0x81, DCP_INF_LOG = 0x82,
    DCP_RSP_ACK = 0xB0, DCP_RSP_NACK = 0xB1, DCP_RSP_STATE_ACK = 0xB2, DCP_RSP_ERROR_ACK = 0xB3,
    DCP_RSP_LOG_ACK = 0xB4,
    DCP_NTF_STATE_CHANGED = 0xE0, DCP_NTF_LOG = 0xE1,
    DCP_DAT_INPUT_OUTPUT = 0xF0, DCP_DAT_PARAMETER = 0xF1
};

/* Slave states (Table 13). */
enum {
    DCP_ALIVE = 0x00, DCP_CONFIGURATION = 0x01, DCP_PREPARING = 0x02, DCP_PREPARED = 0x03,
    DCP_CONFIGURING = 0x04, DCP_CONFIGURED = 0x05, DCP_INITIALIZING = 0x06,
    DCP_INITIALIZED = 0x07, DCP_SENDING_I = 0x08, DCP_SYNCHRONIZING = 0x09,
    DCP_SYNCHRONIZED = 0x0A, DCP_RUNNING = 0x0B, DCP_COMPUTING = 0x0C, DCP_COMPUTED = 0x0D,
    DCP_SENDING_D = 0x0E, DCP_STOPPING = 0x0F, DCP_STOPPED = 0x10,
    DCP_ERRORHANDLING = 0x11, DCP_ERRORRESOLVED = 0x12,
    DCP_N_STATES = 0x13
};

/* Operating modes (Table 9), data types (Table 2), scopes (Table 102), transports (Table 12). */
enum { DCP_OPMODE_HRT = 0x00, DCP_OPMODE_SRT = 0x01, DCP_OPMODE_NRT = 0x02 };
enum {
    DCP_UINT8 = 0x0, DCP_UINT16 = 0x1, DCP_UINT32 = 0x2, DCP_UINT64 = 0x3, DCP_INT8 = 0x4,
    DCP_INT16 = 0x5, DCP_INT32 = 0x6, DCP_INT64 = 0x7, DCP_FLOAT32 = 0x8, DCP_FLOAT64 = 0x9,
    DCP_STRING = 0xA, DCP_BINARY = 0xB
};
enum { DCP_SCOPE_ALL = 0x0, DCP_SCOPE_INITIALIZATION = 0x1, DCP_SCOPE_RUN = 0x2 };
enum { DCP_TP_UDP_IPV4 = 0x00, DCP_TP_RFCOMM = 0x01, DCP_TP_CAN = 0x02, DCP_TP_USB = 0x03,
       DCP_TP_TCP_IPV4 = 0x04 };

/* Error codes of RSP_nack / RSP_error_ack (Table 104). */
enum {
    DCP_E_NONE = 0x0000,
    DCP_E_PROTOCOL_ERROR_GENERIC = 0x1001, DCP_E_PROTOCOL_ERROR_HEARTBEAT_MISSED = 0x1002,
    DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE = 0x1003,
    DCP_E_PROTOCOL_ERROR_PROPERTY_VIOLATED = 0x1004,
    DCP_E_PROTOCOL_ERROR_STATE_TRANSITION_IN_PROGRESS = 0x1005,
    DCP_E_INVALID_LENGTH = 0x2001, DCP_E_INVALID_LOG_CATEGORY = 0x2002,
    DCP_E_INVALID_LOG_LEVEL = 0x2003, DCP_E_INVALID_LOG_MODE = 0x2004,
    DCP_E_INVALID_MAJOR_VERSION = 0x2005, DCP_E_INVALID_MINOR_VERSION = 0x2006,
    DCP_E_INVALID_NETWORK_INFORMATION = 0x2007, DCP_E_INVALID_OP_MODE = 0x2008,
    DCP_E_INVALID_PAYLOAD = 0x2009, DCP_E_INVALID_SCOPE = 0x200A,
    DCP_E_INVALID_SOURCE_DATA_TYPE = 0x200B, DCP_E_INVALID_START_TIME = 0x200C,
    DCP_E_INVALID_STATE_ID = 0x200D, DCP_E_INVALID_STEPS = 0x200E,
    DCP_E_INVALID_TIME_RESOLUTION = 0x200F, DCP_E_INVALID_TRANSPORT_PROTOCOL = 0x2010,
    DCP_E_INVALID_UUID = 0x2011, DCP_E_INVALID_VALUE_REFERENCE = 0x2012,
    DCP_E_INVALID_SEQUENCE_ID = 0x2013,
    DCP_E_INCOMPLETE_CONFIG_GAP_INPUT_POS = 0x3001, DCP_E_INCOMPLETE_CONFIG_GAP_OUTPUT_POS = 0x3002,
    DCP_E_INCOMPLETE_CONFIG_GAP_TUNABLE_POS = 0x3003, DCP_E_INCOMPLETE_CONFIG_NW_INFO_INPUT = 0x3004,
    DCP_E_INCOMPLETE_CONFIG_NW_INFO_OUTPUT = 0x3005,
    DCP_E_INCOMPLETE_CONFIG_NW_INFO_TUNABLE = 0x3006, DCP_E_INCOMPLETE_CONFIG_SCOPE = 0x3007,
    DCP_E_INCOMPLETE_CONFIG_STEPS = 0x3008, DCP_E_INCOMPLETE_CONFIG_TIME_RESOLUTION = 0x3009,
    DCP_E_INCOMPLETE_CONFIGURATION = 0x300A,
    DCP_E_NOT_SUPPORTED_LOG_ON_NOTIFICATION = 0x4001, DCP_E_NOT_SUPPORTED_LOG_ON_REQUEST = 0x4002,
    DCP_E_NOT_SUPPORTED_VARIABLE_STEPS = 0x4003, DCP_E_NOT_SUPPORTED_TRANSPORT_PROTOCOL = 0x4004,
    DCP_E_NOT_SUPPORTED_PDU = 0x4005, DCP_E_NOT_SUPPORTED_PDU_SIZE = 0x4006
};

/* Codec results (negative: the datagram or the PDU is rejected). */
enum {
    DCP_OK = 0,
    DCP_ERR_EMPTY = -1,     /* zero bytes */
    DCP_ERR_TYPE = -2,      /* type_id not defined by DCP 1.0 */
    DCP_ERR_SHORT = -3,     /* fewer bytes than the type's layout needs (truncated) */
    DCP_ERR_LENGTH = -4,    /* more bytes than a fixed-length type has */
    DCP_ERR_TOO_BIG = -5,   /* more than DCP_MAX_PDU bytes */
    DCP_ERR_SPACE = -6,     /* encode: output buffer too small */
    DCP_ERR_ARG = -7        /* NULL pointer */
};

/* One decoded PDU. A PDU type uses only some fields (Table 62); the others are left zero.
 * `seq` is pdu_seq_id in requests and data, resp_seq_id in responses; `node` is receiver in
 * requests and sender in responses and notifications; `vr` is target_vr (CFG_input),
 * source_vr (CFG_output) or parameter_vr. `payload` points into the decoded datagram (or the
 * caller's bytes when encoding): DAT payloads, CFG_parameter values, log_arg_val, log_entries,
 * or the medium-specific bytes of a network-information PDU of a non-IPv4 transport. */
typedef struct dcp_pdu {
    uint8_t type_id;
    uint8_t node;
    uint16_t seq;
    uint8_t state_id;
    uint8_t op_mode;
    uint8_t major_version;
    uint8_t minor_version;
    uint8_t source_data_type;
    uint8_t transport_protocol;
    uint8_t scope;
    uint8_t log_category;
    uint8_t log_level;
    uint8_t log_mode;
    uint8_t log_max_num;
    uint8_t log_template_id;
    uint16_t exp_seq_id;
    uint16_t error_code;
    uint16_t data_id;
    uint16_t param_id;
    uint16_t pos;
    uint16_t port;
    uint32_t ip_address;  /* IPv4 as a number: 127.0.0.1 is 0x7F000001 (sent little-endian) */
    uint32_t numerator;
    uint32_t denominator;
    uint32_t steps;
    int64_t time;
    uint64_t vr;
    uint8_t slave_uuid[16];
    const uint8_t *payload;
    uint32_t payload_len;
} dcp_pdu;

/* Decode `len` bytes into `out` (zeroed first). DCP_OK or a DCP_ERR_* code. */
int dcp_decode(const uint8_t *buf, size_t len, dcp_pdu *out);
/* Encode `pdu` into `buf`; the number of bytes written, or a DCP_ERR_* code. */
int dcp_encode(const dcp_pdu *pdu, uint8_t *buf, size_t cap);
/* The fixed length of a type (its minimum for the variable-length ones), 0 if unknown. */
size_t dcp_min_length(uint8_t type_id);
/* 1 if the type has a trailing variable part (payload, log data, medium-specific bytes). */
int dcp_is_variable_length(uint8_t type_id);
/* Name of a type, a state or an error code ("?" if unknown): for logs and messages. */
const char *dcp_type_name(uint8_t type_id);
const char *dcp_state_name(uint8_t state_id);
const char *dcp_error_name(uint16_t code);

/* Data types: size in bytes of a numeric type (0 for string/binary/unknown); whether Table 11
 * allows a value of type `from` to be received by a variable of type `to`; value conversion
 * between numeric types (src/dst point to native C values of those types). */
size_t dcp_type_size(uint8_t type);
int dcp_conversion_allowed(uint8_t from, uint8_t to);
int dcp_convert(uint8_t from, const void *src, uint8_t to, void *dst);
/* Little-endian <-> native for one numeric value of `type` (no-ops on little-endian hosts,
 * byte swaps elsewhere). */
void dcp_value_from_wire(uint8_t type, const uint8_t *wire, void *native);
void dcp_value_to_wire(uint8_t type, const void *native, uint8_t *wire);
/* A native value of numeric `type` as a double (how an FMI Real, Integer or Boolean carries it),
 * and a double as a native value of `type`, by C's conversions (an integer beyond 2^53 rounds,
 * a double out of an integer type's range is the C cast's). */
double dcp_native_to_double(uint8_t type, const void *native);
void dcp_double_to_native(uint8_t type, double x, void *native);

#endif
