/* DCP data types (section 3.1.10): sizes, the allowed conversions of Table 11, and value
 * conversion between the numeric types. */
#include "dcp.h"

#include <string.h>

size_t dcp_type_size(uint8_t type)
{
    switch (type) {
    case DCP_UINT8: case DCP_INT8: return 1;
    case DCP_UINT16: case DCP_INT16: return 2;
    case DCP_UINT32: case DCP_INT32: case DCP_FLOAT32: return 4;
    case DCP_UINT64: case DCP_INT64: case DCP_FLOAT64: return 8;
    default: return 0;
    }
}

/* Table 11: a received value may only widen without loss (rows: sender, bits: receiver). */
int dcp_conversion_allowed(uint8_t from, uint8_t to)
{
#define B(t) (1u << (t))
    static const unsigned allowed[12] = {
        [DCP_UINT8] = B(DCP_UINT8) | B(DCP_UINT16) | B(DCP_UINT32) | B(DCP_UINT64) |
                      B(DCP_INT16) | B(DCP_INT32) | B(DCP_INT64) | B(DCP_FLOAT32) |
                      B(DCP_FLOAT64),
        [DCP_UINT16] = B(DCP_UINT16) | B(DCP_UINT32) | B(DCP_UINT64) | B(DCP_INT32) |
                       B(DCP_INT64) | B(DCP_FLOAT32) | B(DCP_FLOAT64),
        [DCP_UINT32] = B(DCP_UINT32) | B(DCP_UINT64) | B(DCP_INT64) | B(DCP_FLOAT64),
        [DCP_UINT64] = B(DCP_UINT64),
        [DCP_INT8] = B(DCP_INT8) | B(DCP_INT16) | B(DCP_INT32) | B(DCP_INT64) |
                     B(DCP_FLOAT32) | B(DCP_FLOAT64),
        [DCP_INT16] = B(DCP_INT16) | B(DCP_INT32) | B(DCP_INT64) | B(DCP_FLOAT32) |
                      B(DCP_FLOAT64),
        [DCP_INT32] = B(DCP_INT32) | B(DCP_INT64) | B(DCP_FLOAT64),
        [DCP_INT64] = B(DCP_INT64),
        [DCP_FLOAT32] = B(DCP_FLOAT32) | B(DCP_FLOAT64),
        [DCP_FLOAT64] = B(DCP_FLOAT64),
        [DCP_STRING] = B(DCP_STRING),
        [DCP_BINARY] = B(DCP_BINARY),
    };
#undef B
    if (from > DCP_BINARY || to > DCP_BINARY) return 0;
    return (allowed[from] >> to) & 1u;
}

/* Read any numeric value as the widest type of its kind, then narrow to the target. Only
 * conversions allowed by Table 11 are requested, so no value is lost. */
int dcp_convert(uint8_t from, const void *src, uint8_t to, void *dst)
{
    if (!src || !dst || !dcp_type_size(from) || !dcp_type_size(to)) return -1;
    if (from == to) { memcpy(dst, src, dcp_type_size(to)); return 0; }
    int is_float = 0, is_signed = 0;
    double d = 0; int64_t i = 0; uint64_t u = 0;
    switch (from) {
    case DCP_UINT8: { uint8_t v; memcpy(&v, src, 1); u = v; break; }
    case DCP_UINT16: { uint16_t v; memcpy(&v, src, 2); u = v; break; }
    case DCP_UINT32: { uint32_t v; memcpy(&v, src, 4); u = v; break; }
    case DCP_UINT64: memcpy(&u, src, 8); break;
    case DCP_INT8: { int8_t v; memcpy(&v, src, 1); i = v; is_signed = 1; break; }
    case DCP_INT16: { int16_t v; memcpy(&v, src, 2); i = v; is_signed = 1; break; }
    case DCP_INT32: { int32_t v; memcpy(&v, src, 4); i = v; is_signed = 1; break; }
    case DCP_INT64: memcpy(&i, src, 8); is_signed = 1; break;
    case DCP_FLOAT32: { float v; memcpy(&v, src, 4); d = v; is_float = 1; break; }
    case DCP_FLOAT64: memcpy(&d, src, 8); is_float = 1; break;
    default: return -1;
    }
    if (!is_float) d = is_signed ? (double)i : (double)u;
    if (!is_signed && !is_float) i = (int64_t)u;
    if (is_signed) u = (uint64_t)i;
    switch (to) {
    case DCP_UINT8: { uint8_t v = (uint8_t)u; memcpy(dst, &v, 1); break; }
    case DCP_UINT16: { uint16_t v = (uint16_t)u; memcpy(dst, &v, 2); break; }
    case DCP_UINT32: { uint32_t v = (uint32_t)u; memcpy(dst, &v, 4); break; }
    case DCP_UINT64: memcpy(dst, &u, 8); break;
    case DCP_INT8: { int8_t v = (int8_t)i; memcpy(dst, &v, 1); break; }
    case DCP_INT16: { int16_t v = (int16_t)i; memcpy(dst, &v, 2); break; }
    case DCP_INT32: { int32_t v = (int32_t)i; memcpy(dst, &v, 4); break; }
    case DCP_INT64: memcpy(dst, &i, 8); break;
    case DCP_FLOAT32: { float v = (float)d; memcpy(dst, &v, 4); break; }
    case DCP_FLOAT64: memcpy(dst, &d, 8); break;
    default: return -1;
    }
    return 0;
}

static int host_is_little_endian(void)
{
    const uint16_t one = 1;
    uint8_t b;
    memcpy(&b, &one, 1);
    return b == 1;
}

static void copy_ordered(const uint8_t *from, uint8_t *to, size_t n)
{
    if (host_is_little_endian()) { memcpy(to, from, n); return; }
    for (size_t k = 0; k < n; k++) to[k] = from[n - 1 - k];
}

void dcp_value_from_wire(uint8_t type, const uint8_t *wire, void *native)
{
    copy_ordered(wire, (uint8_t *)native, dcp_type_size(type));
}

void dcp_value_to_wire(uint8_t type, const void *native, uint8_t *wire)
{
    copy_ordered((const uint8_t *)native, wire, dcp_type_size(type));
}

double dcp_native_to_double(uint8_t type, const void *native)
{
    switch (type) {
    case DCP_UINT8: { uint8_t v; memcpy(&v, native, 1); return v; }
    case DCP_UINT16: { uint16_t v; memcpy(&v, native, 2); return v; }
    case DCP_UINT32: { uint32_t v; memcpy(&v, native, 4); return v; }
    case DCP_UINT64: { uint64_t v; memcpy(&v, native, 8); return (double)v; }
    case DCP_INT8: { int8_t v; memcpy(&v, native, 1); return v; }
    case DCP_INT16: { int16_t v; memcpy(&v, native, 2); return v; }
    case DCP_INT32: { int32_t v; memcpy(&v, native, 4); return v; }
    case DCP_INT64: { int64_t v; memcpy(&v, native, 8); return (double)v; }
    case DCP_FLOAT32: { float v; memcpy(&v, native, 4); return v; }
    default: { double v; memcpy(&v, native, 8); return v; }
    }
}

void dcp_double_to_native(uint8_t type, double x, void *native)
{
    switch (type) {
    case DCP_UINT8: { uint8_t v = (uint8_t)x; memcpy(native, &v, 1); break; }
    case DCP_UINT16: { uint16_t v = (uint16_t)x; memcpy(native, &v, 2); break; }
    case DCP_UINT32: { uint32_t v = (uint32_t)x; memcpy(native, &v, 4); break; }
    case DCP_UINT64: { uint64_t v = (uint64_t)x; memcpy(native, &v, 8); break; }
    case DCP_INT8: { int8_t v = (int8_t)x; memcpy(native, &v, 1); break; }
    case DCP_INT16: { int16_t v = (int16_t)x; memcpy(native, &v, 2); break; }
    case DCP_INT32: { int32_t v = (int32_t)x; memcpy(native, &v, 4); break; }
    case DCP_INT64: { int64_t v = (int64_t)x; memcpy(native, &v, 8); break; }
    case DCP_FLOAT32: { float v = (float)x; memcpy(native, &v, 4); break; }
    default: memcpy(native, &x, 8); break;
    }
}
