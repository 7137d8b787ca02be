/* Part of emulator.c, which includes it once (one translation unit, so the compiled code is that
 * of one file): the configuration file the Python side writes: the FMU, its variables, limits, safe hold, the real-time settings. */

/* ---- configuration ---- */

static void read_config(emulator *e, const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) die("cannot read the configuration %s: %s", path, strerror(errno));
    char line[8192];
    int lineno = 0;
    strcpy(e->bind_ip, "127.0.0.1");
    strcpy(e->master_ip, "127.0.0.1");
    e->watchdog_ms = 49; /* + one tick: the safe hold within 50 ms of the last input */
    e->spin_us = 80;
    e->cpu = -1;
    e->modes = (1 << DCP_OPMODE_SRT) | (1 << DCP_OPMODE_NRT);
    while (fgets(line, sizeof line, f)) {
        lineno++;
        line[strcspn(line, "\r\n")] = 0;
        char key[32] = {0};
        int off = 0;
        if (sscanf(line, "%31s %n", key, &off) < 1 || key[0] == '#') continue;
        const char *rest = line + off;
        int ok = 1;
        if (!strcmp(key, "library")) snprintf(e->library, sizeof e->library, "%s", rest);
        else if (!strcmp(key, "instance")) snprintf(e->instance, sizeof e->instance, "%s", rest);
        else if (!strcmp(key, "guid")) snprintf(e->guid, sizeof e->guid, "%s", rest);
        else if (!strcmp(key, "resources")) snprintf(e->resources, sizeof e->resources, "%s", rest);
        else if (!strcmp(key, "log")) snprintf(e->log_path, sizeof e->log_path, "%s", rest);
        else if (!strcmp(key, "timing")) snprintf(e->timing_path, sizeof e->timing_path, "%s", rest);
        else if (!strcmp(key, "summary")) snprintf(e->summary_path, sizeof e->summary_path, "%s", rest);
        else if (!strcmp(key, "bind")) ok = sscanf(rest, "%63s", e->bind_ip) == 1;
        else if (!strcmp(key, "port")) { unsigned p; ok = sscanf(rest, "%u", &p) == 1 && p < 65536; e->port = (uint16_t)p; }
        else if (!strcmp(key, "master")) { unsigned p; ok = sscanf(rest, "%63s %u", e->master_ip, &p) == 2 && p < 65536; e->master_port = (uint16_t)p; }
        else if (!strcmp(key, "resolution")) ok = sscanf(rest, "%u %u", &e->res_num, &e->res_den) == 2 && e->res_num && e->res_den;
        else if (!strcmp(key, "watchdog_ms")) ok = sscanf(rest, "%ld", &e->watchdog_ms) == 1 && e->watchdog_ms >= 0;
        else if (!strcmp(key, "spin_us")) ok = sscanf(rest, "%ld", &e->spin_us) == 1 && e->spin_us >= 0;
        else if (!strcmp(key, "rt_priority")) ok = sscanf(rest, "%d", &e->rt_priority) == 1 && e->rt_priority >= 0 && e->rt_priority <= 99;
        else if (!strcmp(key, "cpu")) ok = sscanf(rest, "%d", &e->cpu) == 1 && e->cpu >= -1;
        else if (!strcmp(key, "mlock")) ok = sscanf(rest, "%d", &e->mlock) == 1;
        else if (!strcmp(key, "modes")) {
            e->modes = 0;
            if (strstr(rest, "SRT")) e->modes |= 1 << DCP_OPMODE_SRT;
            if (strstr(rest, "NRT")) e->modes |= 1 << DCP_OPMODE_NRT;
            ok = e->modes != 0;
        } else if (!strcmp(key, "uuid")) {
            ok = strlen(rest) >= 32;
            for (int i = 0; ok && i < 16; i++) { unsigned v; ok = sscanf(rest + 2 * i, "%2x", &v) == 1; e->uuid[i] = (uint8_t)v; }
        } else if (!strcmp(key, "var")) {
            if (e->n_vars >= MAX_VARS) die("%s:%d: more than %d variables", path, lineno, MAX_VARS);
            var *v = &e->vars[e->n_vars];
            unsigned long long vr;
            unsigned type, fvr;
            int n = 0;
            ok = sscanf(rest, "%llu %c %u %c %u %lf %n", &vr, &v->causality, &type, &v->fmi_type, &fvr, &v->start, &n) == 6 &&
                 strchr("iop", v->causality) && strchr("RIB", v->fmi_type) && dcp_type_size((uint8_t)type);
            if (ok) {
                v->dcp_vr = vr;
                v->dcp_type = (uint8_t)type;
                v->fmi_vr = fvr;
                v->value = v->start;
                v->min = v->max = NAN;
                snprintf(v->name, sizeof v->name, "%s", rest + n);
                e->n_vars++;
            }
        } else if (!strcmp(key, "heartbeat_ms")) {
            ok = sscanf(rest, "%ld", &e->heartbeat_ms) == 1 && e->heartbeat_ms >= 0;
        } else if (!strcmp(key, "data_window")) {
            ok = sscanf(rest, "%u", &e->data_window) == 1;
        } else if (!strcmp(key, "key_file")) {
            snprintf(e->key_file, sizeof e->key_file, "%s", rest);
        } else if (!strcmp(key, "limit_mode")) {
            ok = !strcmp(rest, "clamp") || !strcmp(rest, "refuse");
            e->limit_refuse = !strcmp(rest, "refuse");
        } else if (!strcmp(key, "limit") || !strcmp(key, "rate")) {
            unsigned long long vr;
            double a = NAN, b = NAN;
            int limit = !strcmp(key, "limit");
            ok = limit ? sscanf(rest, "%llu %lf %lf", &vr, &a, &b) == 3
                       : sscanf(rest, "%llu %lf", &vr, &a) == 2 && a > 0;
            var *v = NULL;
            for (int i = 0; ok && i < e->n_vars; i++)
                if (e->vars[i].dcp_vr == vr && e->vars[i].causality == 'i') v = &e->vars[i];
            if (ok && !v) die("%s:%d: %s names vr %llu, which is not an input", path, lineno, key, vr);
            if (ok && limit) { v->min = a; v->max = b; }
            else if (ok) v->rate = a;
        } else if (!strcmp(key, "hold")) {
            unsigned long long vr;
            double value;
            ok = sscanf(rest, "%llu %lf", &vr, &value) == 2;
            int found = 0;
            for (int i = 0; ok && i < e->n_vars; i++)
                if (e->vars[i].dcp_vr == vr && e->vars[i].causality == 'i') {
                    e->vars[i].hold = 1;
                    e->vars[i].hold_value = value;
                    found = 1;
                }
            if (ok && !found) die("%s:%d: hold names vr %llu, which is not an input", path, lineno, vr);
        } else die("%s:%d: unknown item '%s'", path, lineno, key);
        if (!ok) die("%s:%d: malformed '%s' line", path, lineno, key);
    }
    fclose(f);
    if (!e->library[0] || !e->instance[0] || !e->res_num) die("%s: library, instance and resolution are required", path);
}
