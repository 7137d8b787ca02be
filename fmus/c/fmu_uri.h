/* The FMU's resource location (fmi2Instantiate's fmuResourceLocation, a URI) as a local path.
 *
 * Accepted: file:///abs/path, file:/abs/path and file://localhost/abs/path, with %XX escapes
 * decoded ("%20" -> ' '); a malformed escape is kept as written. A plain absolute path is taken
 * as it is (some importers pass one). Anything else (another host, a relative or non-file URI,
 * an escaped NUL) gives NULL: the resources cannot be reached as local files.
 * The result is malloc'ed; the caller frees it.
 */
#ifndef FMU_URI_H
#define FMU_URI_H

#include <stdlib.h>
#include <string.h>

static int fmu_hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* True when s starts with the host name "localhost" in any letter case. */
static int fmu_is_localhost(const char *s) {
    const char *h = "localhost";
    for (; *h; h++, s++)
        if (*s == '\0' || (*s | 0x20) != *h) return 0;
    return 1;
}

static char *fmu_uri_to_path(const char *uri) {
    if (!uri) return NULL;
    if (uri[0] == '/') {
        char *out = (char *)malloc(strlen(uri) + 1);
        if (out) strcpy(out, uri);
        return out;
    }
    if (strncmp(uri, "file:", 5) != 0) return NULL;
    const char *p = uri + 5;
    if (strncmp(p, "//", 2) == 0) {          /* an authority: empty or localhost */
        p += 2;
        if (fmu_is_localhost(p)) p += 9;
    }
    if (*p != '/') return NULL;
    char *out = (char *)malloc(strlen(p) + 1), *o = out;
    if (!out) return NULL;
    for (; *p; p++) {
        int hi, lo;
        if (*p == '%' && (hi = fmu_hex_digit(p[1])) >= 0 && (lo = fmu_hex_digit(p[2])) >= 0) {
            if (hi == 0 && lo == 0) {
                free(out);
                return NULL;
            }
            *o++ = (char)(hi * 16 + lo);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
    return out;
}

#endif
