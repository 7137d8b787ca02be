/* The parameters' start values of the FMU's own modelDescription.xml (next to resources/),
 * applied over the compiled defaults: an FMU whose modelDescription was edited (a copy with
 * other start values) behaves as its modelDescription says, as FMI 2.0 asks of the start
 * values. For FMUs whose variables are tables indexed by value reference per type (Real,
 * Integer and Enumeration, Boolean). An unmodified FMU reads back exactly its compiled values
 * (the generator writes Reals with Python's repr, which strtod turns into the same double).
 *
 * Only causality="parameter" variables are read; a start value that does not parse, or an
 * Integer out of its range, is ignored (fmpy validate reports such a file). No file: nothing
 * changes (the compiled defaults are the modelDescription's). */
#ifndef FMU_MD_STARTS_H
#define FMU_MD_STARTS_H

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double *r; int nr; const int *rkind;               /* Reals; kind 0 = parameter */
    int *iv; int ni; const int *imin; const int *imax;  /* Integers and Enumerations */
    int *b; int nb; const int *bkind;                  /* Booleans (0/1) */
} FmuStartTables;

/* the value of attribute `name` ("name=\"...\"") inside [tag, end); 0 if absent */
static int fmu_md_attr(const char *tag, const char *end, const char *name, char *out, size_t n) {
    size_t len = strlen(name);
    for (const char *s = tag; s + len + 2 < end; s++) {
        if ((s[-1] == ' ' || s[-1] == '\t' || s[-1] == '\n' || s[-1] == '\r') &&
            strncmp(s, name, len) == 0 && s[len] == '=' && s[len + 1] == '"') {
            const char *v = s + len + 2, *q = memchr(v, '"', (size_t)(end - v));
            if (!q || (size_t)(q - v) >= n) return 0;
            memcpy(out, v, (size_t)(q - v));
            out[q - v] = '\0';
            return 1;
        }
    }
    return 0;
}

static char *fmu_md_read(const char *resources_dir) {
    size_t n = strlen(resources_dir) + 32;
    char *file = (char *)malloc(n);
    if (!file) return NULL;
    snprintf(file, n, "%s/../modelDescription.xml", resources_dir);
    FILE *f = fopen(file, "rb");
    free(file);
    if (!f) return NULL;
    char *text = NULL;
    if (fseek(f, 0, SEEK_END) == 0) {
        long size = ftell(f);
        if (size > 0 && fseek(f, 0, SEEK_SET) == 0 && (text = (char *)malloc((size_t)size + 1))) {
            if (fread(text, 1, (size_t)size, f) != (size_t)size) { free(text); text = NULL; }
            else text[size] = '\0';
        }
    }
    fclose(f);
    return text;
}

/* Returns the number of parameters whose start value was applied (-1: no modelDescription). */
static int fmu_apply_md_starts(const char *resources_dir, const FmuStartTables *t) {
    if (!resources_dir) return -1;
    char *text = fmu_md_read(resources_dir);
    if (!text) return -1;
    int applied = 0;
    for (const char *s = strstr(text, "<ScalarVariable"); s; s = strstr(s + 1, "<ScalarVariable")) {
        const char *end = strchr(s, '>');
        if (!end) break;
        char caus[32], vr_text[32], value[64];
        if (!fmu_md_attr(s, end, "causality", caus, sizeof caus) || strcmp(caus, "parameter") != 0)
            continue;
        if (!fmu_md_attr(s, end, "valueReference", vr_text, sizeof vr_text)) continue;
        const char *type = strchr(end, '<');
        if (!type) break;
        const char *tend = strchr(type, '>');
        if (!tend || !fmu_md_attr(type, tend, "start", value, sizeof value)) continue;
        char *stop;
        errno = 0;
        unsigned long vr = strtoul(vr_text, &stop, 10);
        if (*stop || errno) continue;
        if (strncmp(type, "<Real", 5) == 0) {
            double x = strtod(value, &stop);
            if (*stop || vr >= (unsigned long)t->nr || t->rkind[vr] != 0) continue;
            t->r[vr] = x;
        } else if (strncmp(type, "<Integer", 8) == 0 || strncmp(type, "<Enumeration", 12) == 0) {
            long x = strtol(value, &stop, 10);
            if (*stop || vr >= (unsigned long)t->ni || x < t->imin[vr] || x > t->imax[vr]) continue;
            t->iv[vr] = (int)x;
        } else if (strncmp(type, "<Boolean", 8) == 0) {
            if (vr >= (unsigned long)t->nb || t->bkind[vr] != 0) continue;
            if (strcmp(value, "true") == 0 || strcmp(value, "1") == 0) t->b[vr] = 1;
            else if (strcmp(value, "false") == 0 || strcmp(value, "0") == 0) t->b[vr] = 0;
            else continue;
        } else {
            continue;
        }
        applied++;
    }
    free(text);
    return applied;
}

#endif
