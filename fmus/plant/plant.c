/* FMI 2.0 Co-Simulation slave: the underwater manipulator of manipulator.xml simulated by MuJoCo.
 *
 * Frames: {B} = MuJoCo world (z up, gravity -z); {S} = site ft_site; {T} = site tool_tip.
 * Per physics step the plant computes, for every body with a hydro:BODY numeric, buoyancy at the
 * centre of buoyancy, quadratic + linear drag with the velocity relative to the current, angular
 * drag and a one-step-lagged added-mass force, and applies them through xfrc_applied (MuJoCo's own
 * fluid model is off: opt.density = opt.viscosity = 0).  MuJoCo's force/torque sensors see
 * xfrc_applied of the sensor body's subtree, so the wrist sensor feels the probe's weight,
 * buoyancy, drag and added mass.
 *
 * Sign contract of ft_raw_S: wrench the tool side (probe) exerts on the flange side, in {S}, torque
 * about the origin of {S}.  MuJoCo's force/torque sensor reports the opposite (the wrench the
 * parent exerts on the subtree), hence the minus sign in sensor_true().
 *
 * Realism (README "The realistic preset"): with preset = realistic, each realism_*
 * term that is true adds a part of a real electric arm (realism/: drives, harmonic-drive
 * elasticity, Stribeck friction, joint sensors, the F/T sensor chain, flow coherence and vortex
 * shedding, the shell contact); with every term off (preset = ideal) the arithmetic is that of
 * the plant before, bit for bit. The ultrasonic echo and the brake work in both presets.
 *
 * Evaluation order (keeps every output a function of the FMU state only):
 *   doStep: for each physics step k: hydro(x_k) -> acceleration stage (sensors, contacts at x_k)
 *           -> sensor filter update -> Euler -> kinematics of x_{k+1}.
 *   Outputs: q, qd, tool pose/velocity and probe_tilt are those of the new state x_n; the sensor
 *   reading and the contact wrench come from the last acceleration stage (x_{n-1}, i.e. one
 *   physics step old), which saves one constraint solve per communication step.
 */
#include "fmi2Functions.h"
#include "fmi2_common.h"
#include "fmu_rng.h"
#include "fmu_uri.h"
#include "fmu_md_starts.h"
#include <mujoco/mujoco.h>
#include <setjmp.h>
#include <stdint.h>
#include "plant_config.h"
#include "realism/contact_stiffness.h"
#include "realism/drive.h"
#include "realism/elastic_joint.h"
#include "realism/flow_fluctuations.h"
#include "realism/friction.h"
#include "realism/ft_sensor.h"
#include "realism/joint_sensing.h"
#include "realism/link_mass.h"
#include "realism/servo_drive.h"
#include "realism/ultrasound.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define NJ 6
#define MAXB 16
#define HYDRO_N 22
#define N_MATERIAL 5
#define N_PIPE_PHYSICS 3
#define MAX_COMMAND_DELAY 0.005  /* s */
#define CONTACT_IMPEDANCE 0.9

/* ------------------------------------------------------------------ MuJoCo error guard */
/* mju_user_error is a process-wide hook: install ours only while calling MuJoCo, restore after. */
static jmp_buf *g_jmp = NULL;
static char g_mj_error[512];
static void plant_mj_error(const char *msg) {
    snprintf(g_mj_error, sizeof g_mj_error, "%s", msg ? msg : "(no message)");
    if (g_jmp) longjmp(*g_jmp, 1);
}

/* ------------------------------------------------------------------ instance */
typedef struct {            /* everything Get/SetFMUstate must restore besides mjData */
    double r[N_REAL];
    int iv[N_INT];
    double time;
    FmuPhase phase;
    FmuRng rng;             /* sensor noise */
    double lp[6];           /* low-pass filtered true wrench (sign contract), {S} */
    double cob[MAXB][3];    /* centre of buoyancy of each hydro body at the current state, {B} */
    double vcob[MAXB][6];   /* its velocity (angular, linear), {B} */
    double acc[MAXB][6];    /* one-step-lagged acceleration estimate, {B} */
    int kin_valid;          /* position/velocity stages of mjData are current */
    int b[N_BOOL];          /* Boolean variables (0/1) */
    /* realism (only what the active terms use changes) */
    DriveState drive;
    ElasticState elastic;
    JointSensing js;        /* output-side encoders: the links */
    JointSensing jsm;       /* motor-side encoders: the rotors, referred to the joints */
    FtSensor ft;
    FmuRng rng_flow, rng_ft; /* own streams: the ideal noise sequence is untouched */
    double xi[MAXB][3];      /* per-body unit turbulence */
    double shed_phase;       /* vortex-shedding phase (rad) */
    double tau_motor[NJ];
    double tau_joint[NJ];    /* torque of the transmission on the link */
    ServoState servo;        /* preset realistic: the servo drives, rotors and gears */
    int servo_stale;         /* the prediction of the coming step predates a new command */
    int braked;
    double q_brake[NJ], tau_brake[NJ];
} PlantState;

typedef struct {            /* which realism terms act (a realistic preset and the switch on) */
    int encoder, sampling, delay, torque_loop, elastic, friction, ft_sampling, ft_temperature,
        shell, coherence, shedding;
    int servo;              /* preset realistic: servo drives (else torque_source's drives) */
    int motor_friction, hysteresis;  /* of the servo drives */
} Realism;

typedef struct {
    PlantState s;
    FmuLogger log;
    mjModel *m;
    mjData *d;
    int nh;                        /* number of bodies with hydrodynamic data */
    int hbody[MAXB];
    double hydro0[MAXB][HYDRO_N];  /* as in the MJCF */
    double hydro[MAXB][HYDRO_N];   /* scaled by the parameters */
    double rho, alpha_lp, dt;
    int site_ft, site_tip, body_probe, body_pipe, geom_pipe, pair;
    int adr_force, adr_torque;
    double material[N_MATERIAL][7];
    double pipe_physics[N_MATERIAL][N_PIPE_PHYSICS];
    double armature0[NJ], damping0[NJ], frictionloss0[NJ];  /* the MJCF's joint data */
    Realism on;
    DriveCoef dc;
    ElasticCoef ec;
    ServoCoef sc;
    double frictionloss_extra[NJ];  /* servo drives on rigid joints: the motor side's friction */
    JointSensingCoef jc, jcm;  /* output side; motor side (the same sampling, its own quantum) */
    FtSensorCoef fc;
    UltrasonicProbe probe;
    EchoMedia echo;         /* of the specimen and the water (echo_media at initialisation) */
    Shedding shed;
    int hk_probe;           /* index of the probe among the hydro bodies */
    int geom_probe_body;
    double pipe_radius, pipe_half_length;
    double wall, c_wall, rho_wall;  /* the specimen: thickness (m), sound velocity, density */
    mjData *ds;             /* scratch: kinematics of the sensed joints */
    LinkMass links;         /* the links' nominal masses (arm_mass_scale) */
    char *resdir;           /* resources/ as a path: the modelDescription's start values */
} Plant;

typedef struct { PlantState s; mjData *d; } Snapshot;

#define R (p->s.r)
#define LOGE(...) fmu_log(&p->log, fmi2Error, "logStatusError", __VA_ARGS__)

static const double *numeric(const mjModel *m, const char *name, int n) {
    int id = mj_name2id(m, mjOBJ_NUMERIC, name);
    if (id < 0 || m->numeric_size[id] != n) return NULL;
    return m->numeric_data + m->numeric_adr[id];
}

/* ------------------------------------------------------------------ hydrodynamics */
/* 3-vector maths written out (the same products and sums, in the same order, as MuJoCo's
 * mju_mulMatVec3, mju_mulMatTVec3 and mju_cross: the same bits), so that the compiler can keep
 * the per-body work in registers instead of calling into libmujoco a dozen times per body. */
static inline void mat_vec3(double res[3], const double mat[9], const double v[3]) {
    double r0 = mat[0] * v[0] + mat[1] * v[1] + mat[2] * v[2];
    double r1 = mat[3] * v[0] + mat[4] * v[1] + mat[5] * v[2];
    double r2 = mat[6] * v[0] + mat[7] * v[1] + mat[8] * v[2];
    res[0] = r0; res[1] = r1; res[2] = r2;
}

static inline void mat_t_vec3(double res[3], const double mat[9], const double v[3]) {
    double r0 = mat[0] * v[0] + mat[3] * v[1] + mat[6] * v[2];
    double r1 = mat[1] * v[0] + mat[4] * v[1] + mat[7] * v[2];
    double r2 = mat[2] * v[0] + mat[5] * v[1] + mat[8] * v[2];
    res[0] = r0; res[1] = r1; res[2] = r2;
}

static inline void cross3(double res[3], const double a[3], const double b[3]) {
    double r0 = a[1] * b[2] - a[2] * b[1];
    double r1 = a[2] * b[0] - a[0] * b[2];
    double r2 = a[0] * b[1] - a[1] * b[0];
    res[0] = r0; res[1] = r1; res[2] = r2;
}

/* Centre of buoyancy (in {B}) of hydro body k and its velocity (angular, linear, {B}), from the
 * position and velocity stages of mjData (xpos, xmat, cvel, subtree_com). */
static void cob_kinematics(const Plant *p, int k, double cb[3], double vel[6]) {
    const mjModel *m = p->m;
    const mjData *d = p->d;
    int b = p->hbody[k];
    mat_vec3(cb, d->xmat + 9 * b, p->hydro[k] + 1);
    for (int i = 0; i < 3; i++) cb[i] += d->xpos[3 * b + i];
    const double *cv = d->cvel + 6 * b, *com = d->subtree_com + 3 * m->body_rootid[b];
    double r[3] = {cb[0] - com[0], cb[1] - com[1], cb[2] - com[2]}, wxr[3];
    cross3(wxr, cv, r);
    for (int i = 0; i < 3; i++) { vel[i] = cv[i]; vel[3 + i] = cv[3 + i] + wxr[i]; }
}

/* After the position and velocity stages of a new state: every hydro body's CoB and its
 * velocity into the state, where apply_hydro() and the flow coherence read them (computed
 * once per physics step). With `lagged`, also the one-step-lagged acceleration
 * (v_{k+1} - v_k) / dt of each CoB; with `reset` that acceleration is zero. */
static void update_cob(Plant *p, int lagged, int reset) {
    for (int k = 0; k < p->nh; k++) {
        double vel[6];
        cob_kinematics(p, k, p->s.cob[k], vel);
        for (int i = 0; i < 6; i++) {
            if (lagged) p->s.acc[k][i] = reset ? 0.0 : (vel[i] - p->s.vcob[k][i]) / p->dt;
            p->s.vcob[k][i] = vel[i];
        }
    }
}

static void update_acceleration(Plant *p, int reset) { update_cob(p, 1, reset); }

/* Loads of the water on every hydro body for the current state, into xfrc_applied. The current
 * is v_current[3] for every body, or, with per_body, v_current[3 k] for hydro body k; `advance`
 * steps the vortex-shedding phase (a physics step, not the initial state). Reads the CoBs and
 * their velocities from the state (update_cob() of this state). */
static void apply_hydro(Plant *p, const double *v_current, int per_body, int advance) {
    const mjModel *m = p->m;
    mjData *d = p->d;
    const double g = -m->opt.gravity[2], rho = p->rho;
    mju_zero(d->xfrc_applied, 6 * m->nbody);
    for (int k = 0; k < p->nh; k++) {
        int b = p->hbody[k];
        const double *h = p->hydro[k], *Rb = d->xmat + 9 * b;
        const double *vc = per_body ? v_current + 3 * k : v_current;
        const double *cb = p->s.cob[k], *vel = p->s.vcob[k];
        double vrel[3], vb[3], wb[3], fb[3], tb[3], ab[3], alb[3], f[3], t[3];
        for (int i = 0; i < 3; i++) vrel[i] = vel[3 + i] - vc[i];
        mat_t_vec3(vb, Rb, vrel);       /* relative velocity of the CoB, body frame */
        mat_t_vec3(wb, Rb, vel);        /* angular velocity, body frame */
        mat_t_vec3(ab, Rb, p->s.acc[k] + 3);
        mat_t_vec3(alb, Rb, p->s.acc[k]);
        for (int i = 0; i < 3; i++) {
            fb[i] = -(0.5 * rho * h[4 + i] * h[7 + i] * fabs(vb[i]) * vb[i] + h[10 + i] * vb[i])
                    - h[16 + i] * ab[i];
            tb[i] = -h[13 + i] * fabs(wb[i]) * wb[i] - h[19 + i] * alb[i];
        }
        mat_vec3(f, Rb, fb);
        mat_vec3(t, Rb, tb);
        f[2] += rho * h[0] * g;              /* buoyancy, at the CoB */
        if (p->on.shedding && k == p->hk_probe && rho > 0.0 && advance) {
            double axis[3] = {Rb[2], Rb[5], Rb[8]}, lift[3];
            shedding_lift(&p->shed, rho, axis, vrel, p->dt, fmu_rng_normal(&p->s.rng_flow),
                          &p->s.shed_phase, lift);
            for (int i = 0; i < 3; i++) f[i] += lift[i];
        }
        double arm[3] = {cb[0] - d->xipos[3 * b], cb[1] - d->xipos[3 * b + 1],
                         cb[2] - d->xipos[3 * b + 2]}, axf[3];
        cross3(axf, arm, f);                  /* xfrc_applied acts at the body's CoM */
        for (int i = 0; i < 3; i++) {
            d->xfrc_applied[6 * b + i] = f[i];
            d->xfrc_applied[6 * b + 3 + i] = t[i] + axf[i];
        }
    }
}

/* ------------------------------------------------------------------ sensor and outputs */
static void sensor_true(const Plant *p, double w[6]) {
    for (int i = 0; i < 3; i++) {
        w[i] = -p->d->sensordata[p->adr_force + i];
        w[3 + i] = -p->d->sensordata[p->adr_torque + i];
    }
}

/* The zero offset of the reading at time t: bias, drift, and the temperature's drift. */
static double ft_offset(const Plant *p, int i, double t) {
    double off = R[VR_FT_BIAS_S + i] + R[VR_FT_DRIFT_RATE + i] * t;
    if (p->on.ft_temperature) off += R[VR_FT_TEMP_DRIFT_STD + i] * p->s.ft.temp;
    return off;
}

/* Once per physics step, after the acceleration stage: the sensor's low-pass; with
 * realism_ft_sampling the anti-aliasing filter and, when a sample is due, the reading held. */
static void filter_update(Plant *p) {
    double w[6];
    sensor_true(p, w);
    if (!p->on.ft_sampling) {
        for (int i = 0; i < 6; i++) p->s.lp[i] += p->alpha_lp * (w[i] - p->s.lp[i]);
        return;
    }
    for (int i = 0; i < 6; i++) p->s.lp[i] = ft_filter(&p->s.ft, &p->fc, i, w[i]);
    if (++p->s.ft.count < p->fc.every) return;
    p->s.ft.count = 0;
    for (int i = 0; i < 6; i++) {
        double sd = R[VR_FT_NOISE_STD + i];
        double noise = sd > 0 ? sd * fmu_rng_normal(&p->s.rng) : 0.0;
        p->s.ft.held[i] = ft_round(p->s.lp[i] + ft_offset(p, i, p->d->time) + noise,
                                   R[VR_FT_RESOLUTION + i]);
    }
}

/* outward unit normal of the pipe surface at the point of the pipe closest to pt */
static void pipe_normal(const Plant *p, const double pt[3], double n[3]) {
    const double *c = p->d->xpos + 3 * p->body_pipe, *Rp = p->d->xmat + 9 * p->body_pipe;
    double a[3] = {Rp[2], Rp[5], Rp[8]}, r[3] = {pt[0] - c[0], pt[1] - c[1], pt[2] - c[2]};
    double ra = mju_dot3(r, a);
    for (int i = 0; i < 3; i++) n[i] = r[i] - ra * a[i];
    if (mju_normalize3(n) < 1e-12) { n[0] = 0; n[1] = 0; n[2] = 1; }
}

static int is_probe_geom(const Plant *p, int g) { return g >= 0 && p->m->geom_bodyid[g] == p->body_probe; }

/* Contact wrench of the pipe on the probe; call right after an acceleration stage (efc_force is
 * only valid until the next mj_fwdPosition). */
static void contact_outputs(Plant *p) {
    const mjModel *m = p->m;
    const mjData *d = p->d;
    const double *tip = d->site_xpos + 3 * p->site_tip;
    double F[6] = {0}, fn = 0.0;
    int touching = 0;
    for (int c = 0; c < d->ncon; c++) {
        const mjContact *con = d->contact + c;
        if (con->exclude || con->efc_address < 0) continue;
        int g0 = con->geom[0], g1 = con->geom[1];
        int probe_first = is_probe_geom(p, g0) && g1 == p->geom_pipe;
        int probe_second = is_probe_geom(p, g1) && g0 == p->geom_pipe;
        if (!probe_first && !probe_second) continue;
        double fc[6], fw[3], tw[3], n[3], arm[3], axf[3];
        mj_contactForce(m, d, c, fc);   /* contact frame, force of geom[0] on geom[1] */
        mju_mulMatTVec3(fw, con->frame, fc);
        mju_mulMatTVec3(tw, con->frame, fc + 3);
        double sgn = probe_first ? -1.0 : 1.0;  /* -> force of the pipe on the probe */
        for (int i = 0; i < 3; i++) { fw[i] *= sgn; tw[i] *= sgn; arm[i] = con->pos[i] - tip[i]; }
        mju_cross(axf, arm, fw);
        for (int i = 0; i < 3; i++) { F[i] += fw[i]; F[3 + i] += tw[i] + axf[i]; }
        pipe_normal(p, con->pos, n);
        fn += mju_dot3(fw, n);
        touching = 1;
    }
    for (int i = 0; i < 6; i++) R[VR_F_CONTACT_B + i] = F[i];
    R[VR_CONTACT_NORMAL_FORCE] = fn;
    R[VR_IN_CONTACT] = (touching && fn > 0.0) ? 1.0 : 0.0;
}

/* Pose outputs from the sensed joints, as the arm's controller computes them (forward
 * kinematics of the encoder readings), on the scratch mjData. */
static void sensed_pose(Plant *p) {
    const mjModel *m = p->m;
    mjData *ds = p->ds;
    for (int i = 0; i < NJ; i++) ds->qpos[i] = R[VR_Q + i];
    mj_kinematics(m, ds);
    mj_comPos(m, ds);
    const double *tip = ds->site_xpos + 3 * p->site_tip, *Rt = ds->site_xmat + 9 * p->site_tip;
    for (int i = 0; i < 3; i++) R[VR_P_EE_B + i] = tip[i];
    for (int i = 0; i < 9; i++) R[VR_R_EE_B + i] = Rt[i];
    double jp[3 * NJ], jr[3 * NJ];
    mj_jacSite(m, ds, jp, jr, p->site_tip);
    for (int i = 0; i < 3; i++) {
        double v = 0.0, w = 0.0;
        for (int j = 0; j < NJ; j++) { v += jp[NJ * i + j] * R[VR_QD + j]; w += jr[NJ * i + j] * R[VR_QD + j]; }
        R[VR_V_EE_B + i] = v;
        R[VR_V_EE_B + 3 + i] = w;
    }
}

/* What the thickness probe sees: echo time and amplitude (realism/ultrasound.h), from the true
 * geometry: the tilt, the water gap when lifted, the contact force when pressing. */
static void echo_outputs(Plant *p) {
    const double *tip = p->d->site_xpos + 3 * p->site_tip;
    const double *c = p->d->xpos + 3 * p->body_pipe, *Rp = p->d->xmat + 9 * p->body_pipe;
    double r[3] = {tip[0] - c[0], tip[1] - c[1], tip[2] - c[2]}, a[3] = {Rp[2], Rp[5], Rp[8]};
    double along = mju_dot3(r, a), radial[3];
    for (int i = 0; i < 3; i++) radial[i] = r[i] - along * a[i];
    double gap = mju_norm3(radial) - p->pipe_radius, force = R[VR_CONTACT_NORMAL_FORCE];
    int touching = R[VR_IN_CONTACT] > 0.5;
    R[VR_ECHO_TIME] = R[VR_ECHO_AMPLITUDE] = 0.0;
    if (!p->s.iv[VI_PIPE_ENABLED] || fabs(along) > p->pipe_half_length) return;
    echo_in(&p->probe, &p->echo, p->wall, p->c_wall, R[VR_PROBE_TILT],
            touching ? 0.0 : (gap > 0.0 ? gap : 0.0), touching ? force : 0.0,
            &R[VR_ECHO_TIME], &R[VR_ECHO_AMPLITUDE]);
}

/* The rotor's angle and speed referred to the joint (rad, rad/s): the motor side of the
 * harmonic drive's compliance with realism_elasticity, else the link itself (a rigid joint). */
static void motor_side(const Plant *p, double th[NJ], double om[NJ]) {
    for (int i = 0; i < NJ; i++) {
        if (p->on.elastic && p->on.servo) {
            th[i] = p->s.servo.j[i].theta;
            om[i] = p->s.servo.j[i].omega;
        } else if (p->on.elastic) {
            th[i] = p->s.elastic.theta[i];
            om[i] = p->s.elastic.omega[i];
        } else {
            th[i] = p->d->qpos[i];
            om[i] = p->d->qvel[i];
        }
    }
}

/* q_motor, qd_motor: what the motor-side encoders report, sensed as q is (same sampling and
 * delay, velocity by the same filtered difference), quantised by their own counts. */
static void motor_outputs(Plant *p) {
    double th[NJ], om[NJ];
    motor_side(p, th, om);
    for (int i = 0; i < NJ; i++) {
        if (p->on.sampling) {
            R[VR_Q_MOTOR + i] = p->s.jsm.q_pub[i];
            R[VR_QD_MOTOR + i] = p->s.jsm.qd_pub[i];
        } else {
            R[VR_Q_MOTOR + i] = p->on.encoder ? js_quantise(th[i], p->jcm.quantum[i]) : th[i];
            R[VR_QD_MOTOR + i] = om[i];
        }
    }
}

static void compute_outputs(Plant *p, int with_noise) {
    const mjModel *m = p->m;
    const mjData *d = p->d;
    if (p->on.sampling) {
        for (int i = 0; i < NJ; i++) { R[VR_Q + i] = p->s.js.q_pub[i]; R[VR_QD + i] = p->s.js.qd_pub[i]; }
    } else if (p->on.encoder) {
        for (int i = 0; i < NJ; i++) { R[VR_Q + i] = js_quantise(d->qpos[i], p->jc.quantum[i]); R[VR_QD + i] = d->qvel[i]; }
    } else {
        for (int i = 0; i < NJ; i++) { R[VR_Q + i] = d->qpos[i]; R[VR_QD + i] = d->qvel[i]; }
    }
    motor_outputs(p);
    for (int i = 0; i < 6; i++) {
        if (p->on.ft_sampling) { R[VR_FT_RAW_S + i] = p->s.ft.held[i]; continue; }
        double noise = with_noise && R[VR_FT_NOISE_STD + i] > 0 ? R[VR_FT_NOISE_STD + i] * fmu_rng_normal(&p->s.rng) : 0.0;
        if (p->on.ft_temperature)
            R[VR_FT_RAW_S + i] = p->s.lp[i] + ft_offset(p, i, p->s.time) + noise;
        else
            R[VR_FT_RAW_S + i] = p->s.lp[i] + R[VR_FT_BIAS_S + i] + R[VR_FT_DRIFT_RATE + i] * p->s.time + noise;
    }
    const double *tip = d->site_xpos + 3 * p->site_tip, *Rt = d->site_xmat + 9 * p->site_tip;
    if (p->on.sampling || p->on.encoder) {
        sensed_pose(p);
    } else {
        for (int i = 0; i < 3; i++) R[VR_P_EE_B + i] = tip[i];
        for (int i = 0; i < 9; i++) R[VR_R_EE_B + i] = Rt[i];
        double v6[6];
        mj_objectVelocity(m, d, mjOBJ_SITE, p->site_tip, v6, 0);
        for (int i = 0; i < 3; i++) { R[VR_V_EE_B + i] = v6[3 + i]; R[VR_V_EE_B + 3 + i] = v6[i]; }
    }
    double n[3], zt[3] = {Rt[2], Rt[5], Rt[8]};
    pipe_normal(p, tip, n);
    double cosang = -mju_dot3(zt, n);
    R[VR_PROBE_TILT] = acos(cosang > 1.0 ? 1.0 : (cosang < -1.0 ? -1.0 : cosang));
    for (int i = 0; i < NJ; i++) {
        R[VR_TAU_MOTOR + i] = p->s.tau_motor[i];
        R[VR_TAU_JOINT + i] = p->s.tau_joint[i];
    }
    for (int i = 0; i < 3; i++) R[VR_P_EE_TRUE_B + i] = tip[i];
    echo_outputs(p);
}

/* ------------------------------------------------------------------ parameters -> model */
static void rpy_to_quat(const double rpy[3], double q[4]) {
    double qx[4], qy[4], qz[4], t[4];
    double ax[3] = {1, 0, 0}, ay[3] = {0, 1, 0}, az[3] = {0, 0, 1};
    mju_axisAngle2Quat(qx, ax, rpy[0]);
    mju_axisAngle2Quat(qy, ay, rpy[1]);
    mju_axisAngle2Quat(qz, az, rpy[2]);
    mju_mulQuat(t, qz, qy);
    mju_mulQuat(q, t, qx);
}

static int check_nonneg(Plant *p, int vr) {
    if (R[vr] < 0.0) { LOGE("%s = %g must be >= 0", REAL_NAMES[vr], R[vr]); return 0; }
    return 1;
}

/* n physics steps of dt make `period` exactly (to 1e-9 of dt), n >= 1 */
static int whole_physics_steps(Plant *p, int vr, double dt, long *n) {
    if (fmu_whole_steps(R[vr], dt, n)) return 1;
    LOGE("%s = %g s must be a whole multiple of physics_dt = %g s", REAL_NAMES[vr], R[vr], dt);
    return 0;
}

/* The servo drives of preset realistic (realism/servo_drive.h): mode, rates, and per joint the
 * gear, the rotor and the loops; after the joint sensors (the motor encoder's quantum). With
 * realism_elasticity the link's armature is the drive's coupling (servo_predict), else the
 * MJCF's (the rotor turns with the link, the loops run once per physics step on it). */
static int servo_setup(Plant *p, long delay_steps) {
    mjModel *m = p->m;
    ServoCoef *c = &p->sc;
    const Realism *on = &p->on;
    const double dt = p->dt;
    long n = 1;
    if (on->elastic && !fmu_whole_steps(dt, R[VR_DRIVE_PERIOD], &n)) {
        LOGE("physics_dt = %g s must be a whole multiple of drive_period = %g s", dt, R[VR_DRIVE_PERIOD]);
        return 0;
    }
    c->mode = p->s.iv[VI_DRIVE_MODE];
    c->n = (int)n;
    c->h = dt;
    c->dt = dt / (double)n;
    c->inv_dt = 1.0 / c->dt;
    c->inv_n = 1.0 / (double)n;
    c->delay = on->delay ? (int)delay_steps : 0;
    if (c->delay > SERVO_FIFO_MAX) { LOGE("command_delay = %g s is more than %d physics steps of %g s", R[VR_COMMAND_DELAY], SERVO_FIFO_MAX, dt); return 0; }
    double fv = R[VR_DRIVE_VELOCITY_FILTER_CUTOFF];
    if (fv < 0.0) { LOGE("drive_velocity_filter_cutoff = %g Hz must be >= 0", fv); return 0; }
    for (int i = 0; i < NJ; i++) {
        ServoJoint *j = &c->j[i];
        double k1 = R[VR_GEAR_K1 + i], k2 = R[VR_GEAR_K2 + i], k3 = R[VR_GEAR_K3 + i];
        double t1 = R[VR_GEAR_T1 + i], t2 = R[VR_GEAR_T2 + i];
        if (on->elastic && !(k1 > 0.0 && k2 > 0.0 && k3 > 0.0 && t1 >= 0.0 && t2 >= t1 &&
                             R[VR_MOTOR_INERTIA + i] > 0.0)) {
            LOGE("gear_K1..K3[%d] and motor_inertia[%d] must be > 0 and 0 <= gear_T1[%d] <= gear_T2[%d]",
                 i + 1, i + 1, i + 1, i + 1);
            return 0;
        }
        int six[] = {VR_GEAR_HYSTERESIS_LOSS, VR_GEAR_DAMPING, VR_MOTOR_FRICTION_COULOMB,
                     VR_MOTOR_FRICTION_VISCOUS, VR_DRIVE_VELOCITY_GAIN,
                     VR_DRIVE_VELOCITY_INTEGRAL_TIME, VR_DRIVE_POSITION_GAIN};
        for (unsigned q = 0; q < sizeof six / sizeof six[0]; q++) if (!check_nonneg(p, six[q] + i)) return 0;
        /* hysteresis: the elastoplastic element's stiffness is K1 (assumed), its slip torque
         * K1 B / 2 makes the loop's width at zero torque B */
        double th = on->hysteresis ? 0.5 * k1 * R[VR_GEAR_HYSTERESIS_LOSS + i] : 0.0;
        if (on->elastic) gear_setup(&j->gear, k1, k2, k3, t1, t2, k1, th);
        j->d = R[VR_GEAR_DAMPING + i];
        j->jm = R[VR_MOTOR_INERTIA + i];
        j->tc = on->motor_friction ? R[VR_MOTOR_FRICTION_COULOMB + i] : 0.0;
        j->bm = on->motor_friction ? R[VR_MOTOR_FRICTION_VISCOUS + i] : 0.0;
        j->kv = R[VR_DRIVE_VELOCITY_GAIN + i];
        double tn = R[VR_DRIVE_VELOCITY_INTEGRAL_TIME + i];
        j->ki_dt = tn > 0.0 ? j->kv / tn * c->dt : 0.0;
        j->kp = R[VR_DRIVE_POSITION_GAIN + i];
        j->quantum = p->jcm.quantum[i];
        j->inv_quantum = j->quantum > 0.0 ? 1.0 / j->quantum : 0.0;
        j->dt_jm = j->jm > 0.0 ? c->dt / j->jm : 0.0;
        j->slip = j->tc * j->dt_jm;
        j->alpha = fv > 0.0 ? 1.0 - exp(-2.0 * M_PI * fv * c->dt) : 1.0;
        servo_current_loop(j, on->torque_loop ? R[VR_TORQUE_BANDWIDTH + i] : 0.0,
                           p->s.iv[VI_TORQUE_LOOP_ORDER], R[VR_TORQUE_LOOP_DAMPING], c->dt, drive_expm2);
        j->lo = m->actuator_ctrlrange[2 * i];
        j->hi = m->actuator_ctrlrange[2 * i + 1];
        if (on->elastic) m->dof_armature[i] = 0.0;  /* until servo_predict() */
    }
    return 1;
}

/* The realism terms: which act, their constants, and what they change in the model. Every
 * change is undone first, so that the ideal preset after a realistic run is the MJCF's plant. */
static int apply_realism(Plant *p) {
    mjModel *m = p->m;
    const double dt = p->dt;
    int preset = p->s.iv[VI_PRESET], real = preset >= 1, *b = p->s.b;
    Realism on = {real && b[VB_REALISM_ENCODER], real && b[VB_REALISM_JOINT_SAMPLING],
                  real && b[VB_REALISM_COMMAND_DELAY], real && b[VB_REALISM_TORQUE_LOOP],
                  real && b[VB_REALISM_ELASTICITY], real && b[VB_REALISM_FRICTION],
                  real && b[VB_REALISM_FT_SAMPLING], real && b[VB_REALISM_FT_TEMPERATURE],
                  real && b[VB_REALISM_SHELL_CONTACT], real && b[VB_REALISM_FLOW_COHERENCE],
                  real && b[VB_REALISM_VORTEX_SHEDDING], preset == 1, 0, 0};
    on.motor_friction = on.servo && b[VB_REALISM_MOTOR_FRICTION];
    on.hysteresis = on.servo && on.elastic && b[VB_REALISM_GEAR_HYSTERESIS];
    p->on = on;
    for (int i = 0; i < NJ; i++) {
        m->dof_armature[i] = p->armature0[i];
        m->dof_damping[i] = p->damping0[i];
        m->dof_frictionloss[i] = p->frictionloss0[i];
    }
    int checks[] = {VR_JOINT_SAMPLE_PERIOD, VR_VELOCITY_FILTER_CUTOFF, VR_COMMAND_DELAY,
                    VR_TORQUE_LOOP_DAMPING, VR_FT_SAMPLE_PERIOD, VR_FT_TEMP_TIME_CONSTANT,
                    VR_PIPE_WALL_THICKNESS, VR_PROBE_HOLDER_STIFFNESS, VR_PROBE_HOLDER_LOSS_FACTOR,
                    VR_WATER_TEMPERATURE};
    for (unsigned i = 0; i < sizeof checks / sizeof checks[0]; i++) if (!check_nonneg(p, checks[i])) return 0;
    for (int i = 0; i < 6; i++) {
        int six[] = {VR_TORQUE_BANDWIDTH, VR_MOTOR_INERTIA, VR_JOINT_STIFFNESS, VR_TRANSMISSION_DAMPING,
                     VR_FRICTION_COULOMB, VR_FRICTION_BREAKAWAY, VR_FRICTION_STRIBECK_VELOCITY,
                     VR_FRICTION_VISCOUS, VR_FT_RESOLUTION, VR_FT_TEMP_DRIFT_STD};
        for (unsigned j = 0; j < sizeof six / sizeof six[0]; j++) if (!check_nonneg(p, six[j] + i)) return 0;
    }
    /* drives: delay, limits, torque loop */
    long nd = 0;
    if (R[VR_COMMAND_DELAY] > MAX_COMMAND_DELAY + 1e-12) { LOGE("command_delay = %g s must be in [0, %g] s", R[VR_COMMAND_DELAY], MAX_COMMAND_DELAY); return 0; }
    if (on.delay && R[VR_COMMAND_DELAY] > 0.0 && !whole_physics_steps(p, VR_COMMAND_DELAY, dt, &nd)) return 0;
    if (nd > DRIVE_DELAY_MAX) { LOGE("command_delay = %g s is more than %d physics steps of %g s", R[VR_COMMAND_DELAY], DRIVE_DELAY_MAX, dt); return 0; }
    p->dc.delay = (int)nd;
    for (int i = 0; i < NJ; i++) {
        p->dc.lo[i] = m->actuator_ctrlrange[2 * i];
        p->dc.hi[i] = m->actuator_ctrlrange[2 * i + 1];
        drive_setup(&p->dc, i, on.torque_loop ? R[VR_TORQUE_BANDWIDTH + i] : 0.0,
                    p->s.iv[VI_TORQUE_LOOP_ORDER], R[VR_TORQUE_LOOP_DAMPING], dt);
    }
    /* elasticity (torque_source): the motor inertia moves from the MJCF's armature to the
     * motor side; the servo drives' is set up with them below */
    for (int i = 0; i < NJ && on.elastic && !on.servo; i++) {
        if (!(R[VR_JOINT_STIFFNESS + i] > 0.0 && R[VR_MOTOR_INERTIA + i] > 0.0)) {
            LOGE("joint_stiffness[%d] and motor_inertia[%d] must be > 0 with realism_elasticity", i + 1, i + 1);
            return 0;
        }
        elastic_setup(&p->ec, i, R[VR_JOINT_STIFFNESS + i], R[VR_TRANSMISSION_DAMPING + i],
                      R[VR_MOTOR_INERTIA + i], dt);
        m->dof_armature[i] = p->ec.armature[i];
    }
    /* servo drives on rigid joints: the motor side's friction joins the joint's */
    for (int i = 0; i < NJ; i++) {
        int rigid_motor = on.servo && !on.elastic && on.motor_friction;
        p->frictionloss_extra[i] = rigid_motor ? R[VR_MOTOR_FRICTION_COULOMB + i] : 0.0;
        if (rigid_motor) {
            m->dof_frictionloss[i] += p->frictionloss_extra[i];
            m->dof_damping[i] += R[VR_MOTOR_FRICTION_VISCOUS + i];
        }
    }
    /* friction: Stribeck level at rest now, then per physics step from the velocity */
    for (int i = 0; i < NJ && on.friction; i++) {
        if (!(R[VR_FRICTION_BREAKAWAY + i] >= R[VR_FRICTION_COULOMB + i] && R[VR_FRICTION_STRIBECK_VELOCITY + i] > 0.0)) {
            LOGE("friction_breakaway[%d] must be >= friction_coulomb[%d] and friction_stribeck_velocity[%d] > 0", i + 1, i + 1, i + 1);
            return 0;
        }
        m->dof_damping[i] = R[VR_FRICTION_VISCOUS + i] +
                            (on.servo && !on.elastic && on.motor_friction ? R[VR_MOTOR_FRICTION_VISCOUS + i] : 0.0);
        m->dof_frictionloss[i] = R[VR_FRICTION_BREAKAWAY + i] + p->frictionloss_extra[i];
    }
    /* joint sensors */
    long nj = 1;
    if (on.sampling && !whole_physics_steps(p, VR_JOINT_SAMPLE_PERIOD, dt, &nj)) return 0;
    p->jc.sampling = on.sampling;
    p->jc.every = nj;
    p->jc.period = nj * dt;
    double fv = R[VR_VELOCITY_FILTER_CUTOFF];
    p->jc.alpha = fv > 0.0 ? 1.0 - exp(-2.0 * M_PI * fv * p->jc.period) : 1.0;
    for (int i = 0; i < NJ; i++) {
        int counts = p->s.iv[VI_ENCODER_COUNTS + i];
        p->jc.quantum[i] = on.encoder && counts > 0 ? 2.0 * M_PI / counts : 0.0;
    }
    p->jcm = p->jc;
    for (int i = 0; i < NJ; i++) {
        int counts = p->s.iv[VI_MOTOR_ENCODER_COUNTS + i];
        p->jcm.quantum[i] = on.encoder && counts > 0 ? 2.0 * M_PI / counts : 0.0;
    }
    if (on.servo && !servo_setup(p, nd)) return 0;
    /* F/T sensor */
    long nf = 1;
    if (on.ft_sampling && !whole_physics_steps(p, VR_FT_SAMPLE_PERIOD, dt, &nf)) return 0;
    if (on.ft_temperature && !(R[VR_FT_TEMP_TIME_CONSTANT] > 0.0)) { LOGE("ft_temp_time_constant must be > 0"); return 0; }
    ft_setup(&p->fc, R[VR_FT_CUTOFF], dt, R[VR_FT_TEMP_TIME_CONSTANT] > 0.0 ? R[VR_FT_TEMP_TIME_CONSTANT] : 1.0);
    p->fc.every = nf;
    /* the specimen: its wall, the material's acoustics; the realistic contact */
    int mat = p->s.iv[VI_PIPE_MATERIAL];
    const double *mt = p->material[mat - 1], *ph = p->pipe_physics[mat - 1];
    p->wall = R[VR_PIPE_WALL_THICKNESS] > 0.0 ? R[VR_PIPE_WALL_THICKNESS] : mt[0];
    p->c_wall = mt[6] + ph[0] * (R[VR_WATER_TEMPERATURE] - 293.15);  /* mt[6]: at 20 C */
    p->rho_wall = ph[1];
    echo_media(&p->probe, p->c_wall, p->rho_wall, R[VR_WATER_TEMPERATURE], &p->echo);
    if (on.shell) {
        if (!(R[VR_PROBE_HOLDER_STIFFNESS] > 0.0)) { LOGE("probe_holder_stiffness must be > 0 with realism_shell_contact"); return 0; }
        double k, c, invw = m->body_invweight0[2 * p->body_probe], dimp = CONTACT_IMPEDANCE;
        realistic_contact(mt[1], mt[2], p->wall, ph[2], p->pipe_radius, 2.0 * p->pipe_half_length,
                          R[VR_PROBE_HOLDER_STIFFNESS], R[VR_PROBE_HOLDER_LOSS_FACTOR], 1.0 / invw, &k, &c);
        m->pair_solref[mjNREF * p->pair] = -k * (1.0 - dimp) * invw;
        m->pair_solref[mjNREF * p->pair + 1] = -c * (1.0 - dimp) * invw;
    }
    fmu_rng_seed(&p->s.rng_flow, p->s.iv[VI_SEED], 1);
    fmu_rng_seed(&p->s.rng_ft, p->s.iv[VI_SEED], 2);
    return 1;
}

static int apply_parameters(Plant *p) {
    mjModel *m = p->m;
    double dt = R[VR_PHYSICS_DT];
    if (!(dt >= 1e-5 && dt <= 0.01)) { LOGE("physics_dt = %g s must be in [1e-5, 0.01]", dt); return 0; }
    int vrs[] = {VR_WATER_DENSITY, VR_HYDRO_DRAG_SCALE, VR_HYDRO_LINEAR_SCALE, VR_HYDRO_ANGULAR_SCALE,
                 VR_HYDRO_ADDED_MASS_SCALE, VR_HYDRO_VOLUME_SCALE, VR_FT_CUTOFF};
    for (unsigned i = 0; i < sizeof vrs / sizeof vrs[0]; i++) if (!check_nonneg(p, vrs[i])) return 0;
    for (int i = 0; i < 6; i++) if (!check_nonneg(p, VR_FT_NOISE_STD + i)) return 0;
    int mat = p->s.iv[VI_PIPE_MATERIAL];
    if (mat < 1 || mat > N_MATERIAL) { LOGE("pipe_material = %d must be 1..%d", mat, N_MATERIAL); return 0; }
    for (int i = 0; i < LINK_MASS_N; i++)
        if (!(R[VR_ARM_MASS_SCALE + i] > 0.0)) { LOGE("%s = %g must be > 0", REAL_NAMES[VR_ARM_MASS_SCALE + i], R[VR_ARM_MASS_SCALE + i]); return 0; }
    link_mass_apply(&p->links, m, R + VR_ARM_MASS_SCALE);
    p->dt = dt;
    m->opt.timestep = dt;
    m->opt.density = 0.0;     /* no MuJoCo fluid model: the plant computes the water loads */
    m->opt.viscosity = 0.0;
    p->rho = R[VR_WATER_DENSITY];
    double fc = R[VR_FT_CUTOFF];
    p->alpha_lp = fc > 0.0 ? 1.0 - exp(-2.0 * M_PI * fc * dt) : 1.0;
    for (int k = 0; k < p->nh; k++) {
        for (int i = 0; i < HYDRO_N; i++) p->hydro[k][i] = p->hydro0[k][i];
        p->hydro[k][0] *= R[VR_HYDRO_VOLUME_SCALE];
        for (int i = 0; i < 3; i++) {
            p->hydro[k][4 + i] *= R[VR_HYDRO_DRAG_SCALE];
            p->hydro[k][10 + i] *= R[VR_HYDRO_LINEAR_SCALE];
            p->hydro[k][13 + i] *= R[VR_HYDRO_ANGULAR_SCALE];
            p->hydro[k][16 + i] *= R[VR_HYDRO_ADDED_MASS_SCALE];
            p->hydro[k][19 + i] *= R[VR_HYDRO_ADDED_MASS_SCALE];
        }
        if (p->rho == 0.0)  /* in air: also no added mass */
            for (int i = 16; i < 22; i++) p->hydro[k][i] = 0.0;
    }
    /* pipe pose */
    for (int i = 0; i < 3; i++) m->body_pos[3 * p->body_pipe + i] = R[VR_PIPE_POS_B + i];
    rpy_to_quat(R + VR_PIPE_RPY_B, m->body_quat + 4 * p->body_pipe);
    /* pipe material -> contact pair: direct solref from physical k, c (README, model.py) */
    const double *mt = p->material[mat - 1];
    double invw = m->body_invweight0[2 * p->body_probe], dimp = CONTACT_IMPEDANCE;
    m->pair_solref[mjNREF * p->pair] = -mt[3] * (1.0 - dimp) * invw;
    m->pair_solref[mjNREF * p->pair + 1] = -mt[4] * (1.0 - dimp) * invw;
    double imp[5] = {dimp, dimp, 0.001, 0.5, 2.0};
    for (int i = 0; i < 5; i++) m->pair_solimp[mjNIMP * p->pair + i] = imp[i];
    double fr[5] = {mt[5], mt[5], 0.005, 1e-4, 1e-4};
    for (int i = 0; i < 5; i++) m->pair_friction[5 * p->pair + i] = fr[i];
    m->geom_friction[3 * p->geom_pipe] = mt[5];
    if (p->s.iv[VI_PIPE_ENABLED]) m->opt.disableflags &= ~mjDSBL_CONTACT;
    else m->opt.disableflags |= mjDSBL_CONTACT;
    /* the arm is one kinematic tree: one constraint island, so discovering islands every step
     * only costs time (the solver's result is the same bits) */
    m->opt.disableflags |= mjDSBL_ISLAND;
    /* noise generator */
    fmu_rng_seed(&p->s.rng, p->s.iv[VI_SEED], 0);
    return apply_realism(p);
}

/* ------------------------------------------------------------------ stepping */
static int state_finite(Plant *p, const char **what) {
    const mjData *d = p->d;
    for (int i = 0; i < p->m->nq; i++) if (!isfinite(d->qpos[i]) || fabs(d->qpos[i]) > 1e6) { *what = "qpos"; return 0; }
    for (int i = 0; i < p->m->nv; i++) {
        if (!isfinite(d->qvel[i]) || fabs(d->qvel[i]) > 1e6) { *what = "qvel"; return 0; }
        if (!isfinite(d->qacc[i]) || fabs(d->qacc[i]) > 1e9) { *what = "qacc"; return 0; }
    }
    return 1;
}

static int warnings_total(const mjData *d) {
    int w[] = {mjWARN_INERTIA, mjWARN_CONTACTFULL, mjWARN_CNSTRFULL, mjWARN_BADQPOS,
               mjWARN_BADQVEL, mjWARN_BADQACC, mjWARN_BADCTRL};
    int n = 0;
    for (unsigned i = 0; i < sizeof w / sizeof w[0]; i++) n += d->warning[w[i]].number;
    return n;
}

static void set_ctrl(Plant *p) {
    const mjModel *m = p->m;
    for (int i = 0; i < NJ; i++) {
        double u = R[VR_TAU + i], lo = m->actuator_ctrlrange[2 * i], hi = m->actuator_ctrlrange[2 * i + 1];
        p->d->ctrl[i] = u < lo ? lo : (u > hi ? hi : u);
    }
}

static void kinematics(Plant *p) {
    mj_fwdPosition(p->m, p->d);
    mj_sensorPos(p->m, p->d);
    mj_fwdVelocity(p->m, p->d);
    mj_sensorVel(p->m, p->d);
    p->s.kin_valid = 1;
}

/* The current each hydro body sees (realism_flow_coherence, realism/flow_fluctuations.h). */
static void body_currents(Plant *p, double vb[MAXB][3]) {
    double cp[3], sigma = R[VR_TURBULENCE_STD], L = R[VR_TURBULENCE_LENGTH_SCALE];
    const double *vc = R + VR_V_CURRENT_B, *vt = R + VR_V_TURBULENCE_B;
    for (int i = 0; i < 3; i++) cp[i] = p->s.cob[p->hk_probe][i];
    for (int k = 0; k < p->nh; k++) {
        const double *cb = p->s.cob[k];
        double dx[3] = {cb[0] - cp[0], cb[1] - cp[1], cb[2] - cp[2]};
        body_current(vc, vt, coherence(mju_norm3(dx), L), sigma, p->s.xi[k], vb[k]);
    }
}

/* After a physics step: each body's unit turbulence moves on (exact Gauss-Markov step). */
static void advance_turbulence(Plant *p) {
    double a = exp(-p->dt / R[VR_TURBULENCE_CORRELATION_TIME]);
    for (int k = 0; k < p->nh; k++)
        for (int i = 0; i < 3; i++)
            p->s.xi[k][i] = gauss_markov_step(p->s.xi[k][i], a, fmu_rng_normal(&p->s.rng_flow));
}

/* The water's loads for the current state: one current for every body, or each body's own
 * (realism_flow_coherence). */
static void apply_water(Plant *p) {
    if (p->on.coherence) {
        double vb[MAXB][3];
        body_currents(p, vb);
        apply_hydro(p, &vb[0][0], 1, 1);
    } else {
        apply_hydro(p, R + VR_V_CURRENT_B, 0, 1);
    }
}

static void accel_stage(Plant *p) {
    if (!p->s.kin_valid) { kinematics(p); update_cob(p, 0, 0); }
    apply_water(p);
    mj_forwardSkip(p->m, p->d, mjSTAGE_VEL, 0);
}

/* ------------------------------------------------------------------ servo drives */
/* The command now at the plant's inputs: tau, qd_ref, q_ref */
static void servo_now(const Plant *p, double now[3][NJ]) {
    for (int i = 0; i < NJ; i++) {
        now[0][i] = R[VR_TAU + i];
        now[1][i] = R[VR_QD_REF + i];
        now[2][i] = R[VR_Q_REF + i];
    }
}

/* The command the drives act on in the coming physics step */
static void servo_cmd(const Plant *p, double cmd[3][NJ]) {
    double now[3][NJ];
    servo_now(p, now);
    servo_command(&p->s.servo, &p->sc, now, cmd);
}

/* The coming physics step's gear torque with the link unaccelerated, into the state; with
 * `coupling` also its derivative in the link's acceleration, which becomes the link's armature
 * (before the position stage that builds the mass matrix). */
static void servo_predict(Plant *p, int coupling) {
    double cmd[3][NJ];
    servo_cmd(p, cmd);
    ServoState *s = &p->s.servo;
    for (int i = 0; i < NJ; i++) {
        double c3[3] = {cmd[0][i], cmd[1][i], cmd[2][i]}, g;
        s->tau_bar0[i] = servo_predict_joint(&p->sc, &p->sc.j[i], &s->j[i], c3, p->d->qpos[i],
                                             p->d->qvel[i], &g, &s->g_cache[i], &s->g_digest[i]);
        if (coupling) {
            s->g[i] = g < 0.0 ? g : 0.0;
            p->m->dof_armature[i] = -s->g[i];
        }
    }
}

/* After MuJoCo's physics step from (q0, v0): each joint's drive periods with the link's actual
 * acceleration, kept; the fieldbus moves on; the next step predicted */
static void servo_advance(Plant *p, const double q0[NJ], const double v0[NJ]) {
    double cmd[3][NJ], now[3][NJ];
    servo_cmd(p, cmd);
    ServoState *s = &p->s.servo;
    for (int i = 0; i < NJ; i++) {
        double c3[3] = {cmd[0][i], cmd[1][i], cmd[2][i]};
        double a = (p->d->qvel[i] - v0[i]) / p->dt;
        s->tau_gear[i] = servo_substeps(&p->sc, &p->sc.j[i], &s->j[i], c3, q0[i], v0[i], a);
        p->s.tau_motor[i] = s->j[i].tau_m;
        p->s.tau_joint[i] = s->tau_gear[i];
    }
    servo_now(p, now);
    servo_push(s, &p->sc, now);
    servo_predict(p, 1);
}

/* Rigid joints (no realism_elasticity): the drives' loops run once per physics step on the
 * links, whose inertia holds the rotors' (the MJCF's armature) */
static void servo_rigid(Plant *p) {
    double cmd[3][NJ];
    servo_cmd(p, cmd);
    for (int i = 0; i < NJ; i++) {
        double c3[3] = {cmd[0][i], cmd[1][i], cmd[2][i]};
        unsigned sig = 0;
        double tm = servo_loops(&p->sc, &p->sc.j[i], &p->s.servo.j[i], NULL, c3, p->d->qpos[i],
                                p->sc.inv_dt, NULL, &sig);
        p->d->ctrl[i] = tm;
        p->s.tau_motor[i] = p->s.tau_joint[i] = tm;
    }
}

/* With the brakes on: the drives keep running (their current loops follow the command), the
 * rotors are held where the brakes hold the links, against the drives' torque; the velocity
 * integrals wait (no wind-up against a held rotor). The drives' torques into tau_m. */
static void servo_braked(Plant *p, double tau_m[NJ]) {
    double cmd[3][NJ];
    servo_cmd(p, cmd);
    const double *q = p->s.braked ? p->s.q_brake : p->d->qpos;
    for (int i = 0; i < NJ; i++) {
        ServoJointState *st = &p->s.servo.j[i];
        const ServoJoint *j = &p->sc.j[i];
        double c3[3] = {cmd[0][i], cmd[1][i], cmd[2][i]}, integ = st->integ;
        unsigned sig = 0;
        for (int k = 0; k < p->sc.n; k++)
            servo_loops(&p->sc, j, st, NULL, c3, st->theta, p->sc.inv_dt, NULL, &sig);
        st->integ = integ;
        tau_m[i] = st->tau_m;
        if (p->on.elastic) {
            st->theta = q[i] + gear_deflection(&j->gear, tau_m[i]);
            st->z = st->theta - q[i];
        } else {
            st->theta = q[i];
        }
        st->omega = 0.0;
        p->s.servo.tau_gear[i] = tau_m[i];
    }
}

/* Joint torques that hold the arm still at its state: gravity minus the water's loads (qvel = 0,
 * after the position and velocity stages and apply_hydro). */
static void holding_torque(Plant *p, double tau[NJ]) {
    const mjModel *m = p->m;
    mjData *d = p->d;
    double qf[NJ] = {0};
    for (int k = 0; k < p->nh; k++) {
        int b = p->hbody[k];
        mj_applyFT(m, d, d->xfrc_applied + 6 * b, d->xfrc_applied + 6 * b + 3, d->xipos + 3 * b, b, qf);
    }
    for (int i = 0; i < NJ; i++) tau[i] = d->qfrc_bias[i] - qf[i];
}

/* The servo drives have held the arm at q0 with `hold` before t = 0: gears wound, current
 * loops at the holding torque, the fieldbus full of it (velocity 0, position q0) */
static void servo_start(Plant *p, const double hold[NJ]) {
    ServoState *s = &p->s.servo;
    const double *q = p->d->qpos;
    for (int i = 0; i < NJ; i++) {
        ServoJointState *st = &s->j[i];
        if (p->on.elastic) {
            servo_hold(&p->sc.j[i], st, q[i], hold[i]);
        } else {
            memset(st, 0, sizeof *st);
            st->theta = q[i];
            st->meas = servo_count(&p->sc.j[i], q[i]);
            st->x[0] = st->tau_m = hold[i];
        }
        st->integ = 0.0;
        s->tau_gear[i] = hold[i];
    }
    for (int k = 0; k < SERVO_FIFO_MAX; k++)
        for (int i = 0; i < NJ; i++) {
            s->fifo[k][0][i] = hold[i];
            s->fifo[k][1][i] = 0.0;
            s->fifo[k][2][i] = q[i];
        }
    s->head = 0;
    for (int i = 0; i < NJ; i++) { s->g_cache[i] = 0.0; s->g_digest[i] = 0; }  /* none yet */
    p->s.servo_stale = 0;
    if (p->on.elastic) {
        servo_predict(p, 1);
        p->s.kin_valid = 0;  /* the mass matrix must include the coupling's armature */
    }
}

/* The realism terms' state of an arm that has been held still at q0 by its drives. */
static void realism_start(Plant *p) {
    mjData *d = p->d;
    double hold[NJ];
    holding_torque(p, hold);
    for (int i = 0; i < NJ; i++) {
        double lo = p->dc.lo[i], hi = p->dc.hi[i];
        hold[i] = hold[i] < lo ? lo : (hold[i] > hi ? hi : hold[i]);
        p->s.tau_motor[i] = p->on.delay || p->on.torque_loop || p->on.elastic || p->on.servo ? hold[i] : d->ctrl[i];
        p->s.tau_joint[i] = p->s.tau_motor[i];
        if (p->on.elastic && !p->on.servo) elastic_hold(&p->s.elastic, &p->ec, i, d->qpos[i], hold[i]);
    }
    drive_prefill(&p->s.drive, hold);
    if (p->on.servo) servo_start(p, hold);
    double th[NJ], om[NJ];
    motor_side(p, th, om);
    js_start(&p->s.js, &p->jc, d->qpos);
    js_start(&p->s.jsm, &p->jcm, th);  /* after the holds: the wound springs */
    ft_settle(&p->s.ft, &p->fc, p->s.lp);
    p->s.ft.count = 0;
    p->s.ft.temp = p->on.ft_temperature ? fmu_rng_normal(&p->s.rng_ft) : 0.0;
    for (int i = 0; i < 6; i++) p->s.ft.held[i] = ft_round(p->s.lp[i] + ft_offset(p, i, p->s.time), R[VR_FT_RESOLUTION + i]);
    for (int k = 0; k < p->nh; k++)
        for (int i = 0; i < 3; i++) p->s.xi[k][i] = p->on.coherence ? fmu_rng_normal(&p->s.rng_flow) : 0.0;
    p->s.shed_phase = p->on.shedding ? 2.0 * M_PI * fmu_rng_uniform(&p->s.rng_flow) : 0.0;
    p->s.braked = 0;
}

/* Initial outputs: the arm held still (qacc = 0) in still water, independent of the inputs. */
static void initial_state(Plant *p) {
    mjData *d = p->d;
    mj_resetData(p->m, d);
    for (int i = 0; i < NJ; i++) d->qpos[i] = R[VR_Q0 + i];
    d->time = p->s.time;
    set_ctrl(p);
    kinematics(p);
    update_acceleration(p, 1);
    double still[3] = {0, 0, 0};
    apply_hydro(p, still, 0, 0);
    mju_zero(d->qacc, p->m->nv);
    mj_inverse(p->m, d);
    sensor_true(p, p->s.lp);
    contact_outputs(p);
    p->s.kin_valid = 1;  /* mj_inverse ran the position and velocity stages */
    for (int i = 0; i < NJ; i++) p->s.tau_motor[i] = d->ctrl[i];
    realism_start(p);
    compute_outputs(p, 0);
}

/* ------------------------------------------------------------------ FMI functions */
static void plant_defaults(Plant *p) {
    memset(&p->s, 0, sizeof p->s);
    for (int i = 0; i < N_REAL; i++) R[i] = REAL_START[i];
    for (int i = 0; i < N_INT; i++) p->s.iv[i] = INT_START[i];
    for (int i = 0; i < N_BOOL; i++) p->s.b[i] = BOOL_START[i];
    FmuStartTables t = {R, N_REAL, REAL_KIND, p->s.iv, N_INT, INT_MIN_V, INT_MAX_V, p->s.b, N_BOOL, BOOL_KIND};
    fmu_apply_md_starts(p->resdir, &t);
    p->s.phase = FMU_INSTANTIATED;
}

static int plant_load(Plant *p, const char *resources) {
    char *dir = fmu_uri_to_path(resources);
    if (!dir) { LOGE("no resource location given (need resources/manipulator.xml)"); return 0; }
    size_t n = strlen(dir) + 32;
    char *file = (char *)malloc(n), err[1024] = "";
    snprintf(file, n, "%s%smanipulator.xml", dir, (dir[0] && dir[strlen(dir) - 1] == '/') ? "" : "/");
    free(dir);
    p->m = mj_loadXML(file, NULL, err, sizeof err);
    if (!p->m) { LOGE("cannot load %s: %s", file, err); free(file); return 0; }
    free(file);
    p->d = mj_makeData(p->m);
    mjModel *m = p->m;
    p->site_ft = mj_name2id(m, mjOBJ_SITE, "ft_site");
    p->site_tip = mj_name2id(m, mjOBJ_SITE, "tool_tip");
    p->body_probe = mj_name2id(m, mjOBJ_BODY, "probe");
    p->body_pipe = mj_name2id(m, mjOBJ_BODY, "pipe");
    p->geom_pipe = mj_name2id(m, mjOBJ_GEOM, "pipe");
    p->pair = mj_name2id(m, mjOBJ_PAIR, "probe_pipe");
    int sf = mj_name2id(m, mjOBJ_SENSOR, "ft_force"), st = mj_name2id(m, mjOBJ_SENSOR, "ft_torque");
    if (p->site_ft < 0 || p->site_tip < 0 || p->body_probe < 0 || p->body_pipe < 0 ||
        p->geom_pipe < 0 || p->pair < 0 || sf < 0 || st < 0 || m->nu != NJ || m->nq != NJ) {
        LOGE("manipulator.xml lacks a required element (ft_site, tool_tip, probe, pipe, probe_pipe, "
             "ft_force, ft_torque, or 6 joints/motors)");
        return 0;
    }
    p->adr_force = m->sensor_adr[sf];
    p->adr_torque = m->sensor_adr[st];
    p->nh = 0;
    for (int b = 1; b < m->nbody && p->nh < MAXB; b++) {
        char name[128];
        snprintf(name, sizeof name, "hydro:%s", mj_id2name(m, mjOBJ_BODY, b));
        const double *h = numeric(m, name, HYDRO_N);
        if (!h) continue;
        p->hbody[p->nh] = b;
        memcpy(p->hydro0[p->nh], h, sizeof(double) * HYDRO_N);
        memcpy(p->hydro[p->nh], h, sizeof(double) * HYDRO_N);
        p->nh++;
    }
    for (int k = 0; k < N_MATERIAL; k++) {
        char name[64];
        snprintf(name, sizeof name, "pipe_material:%d", k + 1);
        const double *mt = numeric(m, name, 7);
        if (!mt) { LOGE("manipulator.xml lacks numeric %s (7 values)", name); return 0; }
        memcpy(p->material[k], mt, sizeof(double) * 7);
        snprintf(name, sizeof name, "pipe_physics:%d", k + 1);
        const double *ph = numeric(m, name, N_PIPE_PHYSICS);
        if (!ph) { LOGE("manipulator.xml lacks numeric %s (%d values)", name, N_PIPE_PHYSICS); return 0; }
        memcpy(p->pipe_physics[k], ph, sizeof(double) * N_PIPE_PHYSICS);
    }
    const double *us = numeric(m, "ultrasonic_probe", 5), *sh = numeric(m, "shedding:probe", 3);
    p->geom_probe_body = mj_name2id(m, mjOBJ_GEOM, "probe_body");
    p->hk_probe = -1;
    for (int k = 0; k < p->nh; k++) if (p->hbody[k] == p->body_probe) p->hk_probe = k;
    if (!us || !sh || p->geom_probe_body < 0 || p->hk_probe < 0) {
        LOGE("manipulator.xml lacks numeric ultrasonic_probe (5 values), shedding:probe (3 values), "
             "geom probe_body or numeric hydro:probe");
        return 0;
    }
    p->probe = (UltrasonicProbe){us[0], us[1], us[2], us[3], us[4]};
    p->shed = (Shedding){sh[0], sh[1], sh[2], 2.0 * m->geom_size[3 * p->geom_probe_body],
                         2.0 * m->geom_size[3 * p->geom_probe_body + 1]};
    p->pipe_radius = m->geom_size[3 * p->geom_pipe];
    p->pipe_half_length = m->geom_size[3 * p->geom_pipe + 1];
    for (int i = 0; i < NJ; i++) {
        p->armature0[i] = m->dof_armature[i];
        p->damping0[i] = m->dof_damping[i];
        p->frictionloss0[i] = m->dof_frictionloss[i];
    }
    if (!link_mass_load(&p->links, m)) { LOGE("manipulator.xml lacks a body link1..link6"); return 0; }
    p->ds = mj_makeData(m);
    return p->ds != NULL;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String guid, fmi2String resources,
                                          const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                          fmi2Boolean loggingOn) {
    (void)visible;
    if (!fmu_instance_accepted(cb, instanceName, fmuType, guid, PLANT_GUID, loggingOn))
        return NULL;
    Plant *p = (Plant *)calloc(1, sizeof(Plant));
    if (!p) return NULL;
    fmu_logger_init(&p->log, cb, instanceName, loggingOn);
    p->resdir = fmu_uri_to_path(resources);
    plant_defaults(p);
    jmp_buf jb, *prev_jmp = g_jmp;
    void (*prev_handler)(const char *) = mju_user_error;
    volatile int ok = 0;
    g_jmp = &jb;
    mju_user_error = plant_mj_error;
    if (setjmp(jb) == 0) ok = plant_load(p, resources);
    else LOGE("MuJoCo error while loading the model: %s", g_mj_error);
    mju_user_error = prev_handler;
    g_jmp = prev_jmp;
    if (!ok) {
        if (p->ds) mj_deleteData(p->ds);
        if (p->d) mj_deleteData(p->d);
        if (p->m) mj_deleteModel(p->m);
        free(p->log.name);
        free(p->resdir);
        free(p);
        return NULL;
    }
    p->dt = R[VR_PHYSICS_DT];
    return p;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Plant *p = (Plant *)c;
    if (!p) return;
    mj_deleteData(p->ds);
    mj_deleteData(p->d);
    mj_deleteModel(p->m);
    free(p->log.name);
    free(p->resdir);
    free(p);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                                           fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Plant *)c)->s.time = start;
    return fmi2OK;
}

/* Runs fn(p) with MuJoCo's error hook pointing at a longjmp back here. */
#define GUARDED(p, call, what)                                                              \
    do {                                                                                    \
        jmp_buf jb_, *prev_jmp_ = g_jmp;                                                    \
        void (*prev_h_)(const char *) = mju_user_error;                                     \
        g_jmp = &jb_;                                                                       \
        mju_user_error = plant_mj_error;                                                    \
        if (setjmp(jb_) == 0) { call; }                                                     \
        else { LOGE("MuJoCo error %s at t = %.9g s: %s", what, (p)->s.time, g_mj_error);      \
               status_ = fmi2Error; }                                                       \
        mju_user_error = prev_h_;                                                           \
        g_jmp = prev_jmp_;                                                                  \
    } while (0)

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Plant *p = (Plant *)c;
    if (!apply_parameters(p)) return fmi2Error;
    volatile fmi2Status status_ = fmi2OK;
    GUARDED(p, initial_state(p), "in the initial state");
    if (status_ != fmi2OK) return fmi2Error;
    const char *what;
    if (!state_finite(p, &what)) { LOGE("initial state: %s is not finite", what); return fmi2Error; }
    p->s.phase = FMU_STEPPING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Plant *p = (Plant *)c;
    plant_defaults(p);
    mj_resetData(p->m, p->d);
    return fmi2OK;
}

/* the variable tables behind FMU_TABLE_FUNCTIONS (Get/SetReal, Get/SetInteger) */
static const FmuVariables VARS = {
    N_REAL, N_INT, REAL_NAMES, REAL_KIND, INT_NAMES, INT_MIN_V, INT_MAX_V,
    "%s cannot be set after initialization"};

/* One physics step with the brakes on: the joints stay where they were, at rest; the sensors,
 * the contact and the water loads are those of the held arm (inverse dynamics with qacc = 0),
 * and the brakes take whatever torque holding it needs. */
static void braked_step(Plant *p, const double tau_m[NJ]) {
    mjData *d = p->d;
    if (!p->s.braked) {
        p->s.braked = 1;
        for (int i = 0; i < NJ; i++) p->s.q_brake[i] = d->qpos[i];
    }
    for (int i = 0; i < NJ; i++) { d->qpos[i] = p->s.q_brake[i]; d->qvel[i] = 0.0; d->ctrl[i] = 0.0; d->qfrc_applied[i] = 0.0; }
    kinematics(p);
    update_cob(p, 0, 0);  /* the held state's CoBs; the lagged accelerations stay */
    apply_water(p);
    double hold[NJ];
    holding_torque(p, hold);
    mju_zero(d->qacc, p->m->nv);
    mj_inverse(p->m, d);
    filter_update(p);
    contact_outputs(p);
    for (int i = 0; i < NJ; i++) {
        p->s.tau_brake[i] = hold[i] - tau_m[i];  /* the brake's share; the drives keep theirs */
        if (p->on.elastic && !p->on.servo) elastic_hold(&p->s.elastic, &p->ec, i, d->qpos[i], tau_m[i]);
        p->s.tau_motor[i] = p->s.tau_joint[i] = tau_m[i];
    }
    d->time += p->dt;
    p->s.kin_valid = 1;  /* mj_inverse ran the position and velocity stages */
    update_acceleration(p, 1);
    if (p->on.servo) {
        double now[3][NJ];
        servo_now(p, now);
        servo_push(&p->s.servo, &p->sc, now);
        if (p->on.elastic) { servo_predict(p, 1); p->s.kin_valid = 0; }
    }
}

static fmi2Status plant_steps(Plant *p, long n) {
    const char *what = NULL;
    mjData *d = p->d;
    int w0 = warnings_total(d);
    double tau_m[NJ], v0[NJ], q0[NJ];
    for (long k = 0; k < n; k++) {
        if (p->on.servo && p->s.b[VB_BRAKE]) {
            servo_braked(p, tau_m);
        } else if (p->on.servo) {
            for (int i = 0; i < NJ; i++) tau_m[i] = p->s.servo.j[i].tau_m;
        } else {
            drive_step(&p->s.drive, &p->dc, R + VR_TAU, tau_m);
            for (int i = 0; i < NJ; i++) p->s.tau_motor[i] = p->s.tau_joint[i] = tau_m[i];
        }
        if (p->s.b[VB_BRAKE]) {
            braked_step(p, tau_m);
        } else {
            p->s.braked = 0;
            if (p->on.servo && p->on.elastic && p->s.servo_stale) servo_predict(p, 0);
            p->s.servo_stale = 0;
            if (p->on.servo && !p->on.elastic) servo_rigid(p);
            for (int i = 0; i < NJ; i++) {
                q0[i] = d->qpos[i];
                if (p->on.servo) {
                    if (p->on.elastic) { d->ctrl[i] = 0.0; d->qfrc_applied[i] = p->s.servo.tau_bar0[i]; }
                } else if (p->on.elastic) {
                    d->ctrl[i] = 0.0;
                    d->qfrc_applied[i] = elastic_link_torque(&p->s.elastic, &p->ec, i, d->qpos[i], d->qvel[i], tau_m[i]);
                    p->s.tau_joint[i] = d->qfrc_applied[i];
                } else {
                    d->ctrl[i] = tau_m[i];
                }
                v0[i] = d->qvel[i];
            }
            accel_stage(p);     /* sensors and contact forces at x_k with the held inputs */
            filter_update(p);
            contact_outputs(p);
            if (!state_finite(p, &what) || warnings_total(d) != w0) {
                LOGE("simulation unstable at t = %.9g s (%s)", d->time,
                     what ? what : "MuJoCo warning: bad qacc/qpos/qvel or too many contacts");
                return fmi2Error;
            }
            mj_Euler(p->m, d);
            for (int i = 0; i < NJ && p->on.friction; i++)
                p->m->dof_frictionloss[i] = stribeck_level(d->qvel[i], R[VR_FRICTION_COULOMB + i],
                                                           R[VR_FRICTION_BREAKAWAY + i],
                                                           R[VR_FRICTION_STRIBECK_VELOCITY + i])
                                            + p->frictionloss_extra[i];
            if (p->on.servo && p->on.elastic) {
                servo_advance(p, q0, v0);  /* before the position stage: it sets the armature */
            } else if (p->on.servo) {
                double now[3][NJ];
                servo_now(p, now);
                servo_push(&p->s.servo, &p->sc, now);
            }
            kinematics(p);      /* x_{k+1}: poses and velocities for the outputs and the next step */
            update_acceleration(p, 0);
            for (int i = 0; i < NJ && p->on.elastic && !p->on.servo; i++)
                elastic_advance(&p->s.elastic, &p->ec, i, tau_m[i], (d->qvel[i] - v0[i]) / p->dt);
            if (!state_finite(p, &what)) {
                LOGE("simulation unstable at t = %.9g s (%s not finite)", d->time, what);
                return fmi2Error;
            }
        }
        if (p->on.sampling) {
            double th[NJ], om[NJ];
            motor_side(p, th, om);
            js_step(&p->s.js, &p->jc, d->qpos);
            js_step(&p->s.jsm, &p->jcm, th);
        }
        if (p->on.coherence) advance_turbulence(p);
        if (p->on.ft_temperature)
            p->s.ft.temp = p->fc.temp_a * p->s.ft.temp + p->fc.temp_b * fmu_rng_normal(&p->s.rng_ft);
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Plant *p = (Plant *)c;
    if (p->s.phase != FMU_STEPPING) { LOGE("fmi2DoStep called before initialization or after an error"); return fmi2Error; }
    long n;
    if (!fmu_whole_steps(h, p->dt, &n)) {
        LOGE("communication step %.17g s at t = %.17g s is not a whole multiple of physics_dt = "
             "%.17g s (nominal: n_substeps = %d steps)", h, t, p->dt, p->s.iv[VI_N_SUBSTEPS]);
        return fmi2Error;
    }
    for (int i = 0; i < NJ; i++) {
        int in[] = {VR_TAU + i, VR_QD_REF + i, VR_Q_REF + i};
        for (int k = 0; k < 3; k++)
            if (!isfinite(R[in[k]])) { LOGE("%s is not finite", REAL_NAMES[in[k]]); return fmi2Error; }
    }
    /* without a fieldbus delay the drives act on this step's command at once */
    if (p->on.servo && p->sc.delay == 0) p->s.servo_stale = 1;
    /* the correlation time matters only for turbulence there is (a master may hold zero
     * inputs before the flow's first outputs arrive: a HIL link's first tick) */
    if (p->on.coherence && R[VR_TURBULENCE_STD] > 0.0 && !(R[VR_TURBULENCE_CORRELATION_TIME] > 0.0)) {
        LOGE("turbulence_correlation_time = %g s must be > 0", R[VR_TURBULENCE_CORRELATION_TIME]);
        return fmi2Error;
    }
    volatile fmi2Status status_ = fmi2OK;
    GUARDED(p, status_ = plant_steps(p, n), "during fmi2DoStep");
    if (status_ != fmi2OK) { p->s.phase = FMU_TERMINATED; return fmi2Error; }
    p->s.time = t + h;
    p->d->time = p->s.time;
    compute_outputs(p, 1);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Plant *p = (Plant *)c;
    Snapshot *s = *state ? (Snapshot *)*state : (Snapshot *)calloc(1, sizeof(Snapshot));
    if (!s) return fmi2Error;
    if (!s->d) s->d = mj_makeData(p->m);
    if (!s->d) { free(s); return fmi2Error; }
    s->s = p->s;
    mj_copyData(s->d, p->m, p->d);
    *state = s;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Plant *p = (Plant *)c;
    if (!state) return fmi2Error;
    Snapshot *s = (Snapshot *)state;
    p->s = s->s;
    mj_copyData(p->d, p->m, s->d);
    /* the Stribeck level and the drives' coupling live in the model: those of the restored state */
    for (int i = 0; i < NJ && p->on.friction; i++)
        p->m->dof_frictionloss[i] = stribeck_level(p->d->qvel[i], R[VR_FRICTION_COULOMB + i],
                                                   R[VR_FRICTION_BREAKAWAY + i],
                                                   R[VR_FRICTION_STRIBECK_VELOCITY + i])
                                    + p->frictionloss_extra[i];
    for (int i = 0; i < NJ && p->on.servo && p->on.elastic; i++)
        p->m->dof_armature[i] = -p->s.servo.g[i];
    return fmi2OK;
}

static void snapshot_release(void *snap) {
    Snapshot *s = (Snapshot *)snap;
    if (s->d) mj_deleteData(s->d);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    return fmu_free_snapshot(state, snapshot_release);
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[]) {
    Plant *p = (Plant *)c;
    return fmu_get_bools(&p->log, N_BOOL, p->s.b, vr, nvr, value);
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
    Plant *p = (Plant *)c;
    return fmu_set_bools(&p->log, N_BOOL, BOOL_NAMES, BOOL_KIND, VARS.locked_format, p->s.phase,
                         p->s.b, vr, nvr, value);
}

FMU_LIFECYCLE_FUNCTIONS(Plant)
FMU_TABLE_FUNCTIONS(Plant, VARS, iv)
FMU_NO_STRING_FUNCTIONS
FMU_UNSUPPORTED_FUNCTIONS
