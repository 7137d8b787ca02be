/* Part of emulator.c, which includes it once (one translation unit, so the compiled code is that
 * of one file): the served FMU: loading it, pushing its inputs, pulling its outputs, one fmi2DoStep. */

/* ---- the FMU ---- */

static void fmu_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                       fmi2String category, fmi2String message, ...)
{
    (void)env;
    if (status == fmi2OK) return;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "dcp_slave: FMU %s [%s]: ", instance ? instance : "?", category ? category : "");
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static void *sym(emulator *e, const char *name)
{
    void *p = dlsym(e->dl, name);
    if (!p) die("%s has no %s: not an FMI 2.0 co-simulation binary", e->library, name);
    return p;
}

static void load_fmu(emulator *e)
{
    e->dl = dlopen(e->library, RTLD_NOW | RTLD_LOCAL);
    if (!e->dl) die("cannot load %s: %s", e->library, dlerror());
    e->instantiate = (fmi2InstantiateTYPE *)sym(e, "fmi2Instantiate");
    e->setup_experiment = (fmi2SetupExperimentTYPE *)sym(e, "fmi2SetupExperiment");
    e->enter_init = (fmi2EnterInitializationModeTYPE *)sym(e, "fmi2EnterInitializationMode");
    e->exit_init = (fmi2ExitInitializationModeTYPE *)sym(e, "fmi2ExitInitializationMode");
    e->do_step = (fmi2DoStepTYPE *)sym(e, "fmi2DoStep");
    e->terminate = (fmi2TerminateTYPE *)sym(e, "fmi2Terminate");
    e->free_instance = (fmi2FreeInstanceTYPE *)sym(e, "fmi2FreeInstance");
    e->set_real = (fmi2SetRealTYPE *)sym(e, "fmi2SetReal");
    e->set_integer = (fmi2SetIntegerTYPE *)sym(e, "fmi2SetInteger");
    e->set_boolean = (fmi2SetBooleanTYPE *)sym(e, "fmi2SetBoolean");
    e->get_real = (fmi2GetRealTYPE *)sym(e, "fmi2GetReal");
    e->get_integer = (fmi2GetIntegerTYPE *)sym(e, "fmi2GetInteger");
    e->get_boolean = (fmi2GetBooleanTYPE *)sym(e, "fmi2GetBoolean");
}

static const fmi2CallbackFunctions CALLBACKS = {fmu_logger, calloc, free, NULL, NULL};

/* Write the values of every variable of causality c (or only the held ones) to the FMU. */
static int push(emulator *e, char c, int held_only)
{
    if (!e->fmu) return 0;
    for (int i = 0; i < e->n_vars; i++) {
        var *v = &e->vars[i];
        if (v->causality != c || (held_only && !v->hold) || (c == 'p' && !v->set)) continue;
        fmi2Status s;
        if (v->fmi_type == 'R') { fmi2Real x = v->value; s = e->set_real(e->fmu, &v->fmi_vr, 1, &x); }
        else if (v->fmi_type == 'I') { fmi2Integer x = (fmi2Integer)v->value; s = e->set_integer(e->fmu, &v->fmi_vr, 1, &x); }
        else { fmi2Boolean x = v->value != 0.0; s = e->set_boolean(e->fmu, &v->fmi_vr, 1, &x); }
        if (s > fmi2Warning) {
            fprintf(stderr, "dcp_slave: fmi2Set* of %s failed (status %d)\n", v->name, (int)s);
            return -1;
        }
    }
    return 0;
}

static int pull_outputs(emulator *e)
{
    for (int i = 0; i < e->n_vars; i++) {
        var *v = &e->vars[i];
        if (v->causality != 'o') continue;
        fmi2Status s;
        if (v->fmi_type == 'R') { fmi2Real x; s = e->get_real(e->fmu, &v->fmi_vr, 1, &x); v->value = x; }
        else if (v->fmi_type == 'I') { fmi2Integer x; s = e->get_integer(e->fmu, &v->fmi_vr, 1, &x); v->value = x; }
        else { fmi2Boolean x; s = e->get_boolean(e->fmu, &v->fmi_vr, 1, &x); v->value = x ? 1.0 : 0.0; }
        if (s > fmi2Warning) {
            fprintf(stderr, "dcp_slave: fmi2Get* of %s failed (status %d)\n", v->name, (int)s);
            return -1;
        }
    }
    return 0;
}

static void free_fmu(emulator *e)
{
    if (!e->fmu) return;
    if (!e->terminated) e->terminate(e->fmu);
    e->free_instance(e->fmu);
    e->fmu = NULL;
}

static int leave_init_mode(emulator *e)
{
    if (!e->in_init_mode) return 0;
    if (push(e, 'i', 0) != 0 || e->exit_init(e->fmu) > fmi2Warning) return -1;
    e->in_init_mode = 0;
    return pull_outputs(e);
}

/* One fmi2DoStep over `steps` x resolution. Time is counted in resolution steps, t_k = k h,
 * as the co-simulation master keeps it: a sum of steps would drift from k h in the last bits
 * and a time-dependent model (sensor drift) would not be bit-identical to the in-process run. */
static int fmu_step(emulator *e, uint32_t steps)
{
    uint32_t num, den;
    dcp_slave_resolution(e->slave, &num, &den);
    double res = (double)num / den, h = (double)steps * num / den;
    if (push(e, 'i', 0) != 0) return -1;
    fmi2Status s = e->do_step(e->fmu, e->t, h, fmi2True);
    if (s > fmi2Warning) {
        fprintf(stderr, "dcp_slave: fmi2DoStep at t=%.6f s failed (status %d)\n", e->t, (int)s);
        return -1;
    }
    e->steps_done++;
    e->ticks += steps;
    e->t = (double)e->ticks * res;
    return pull_outputs(e);
}
