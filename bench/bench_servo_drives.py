"""Time of the realistic plant's six servo drives per 1 ms physics step: each joint alone against
the joints side by side (fmus/plant/realism/servo_drive.h).

The plant advances each drive over a physics step (16 drive periods of 62.5 us with the link's
actual acceleration, kept) and predicts the next (the same periods with the link unaccelerated,
and their derivative in the acceleration when the branches went another way). This compiles a
small C harness against the plant's headers with the project's compiler flags, sets the six
drives up with the realistic preset's values (fmus/plant/realism_values.py: CSV mode, second-order
current loop, motor-side friction, gear hysteresis, a 2^17 x 100 count motor encoder), moves the
links on a slow sinusoid (a few rad/s^2, commands following it: a point inspection's motion) and
times both ways of computing the same thing, batch by batch, keeping each batch's fastest of
``--repeats`` (a shared host's preemptions fall out). The two must agree to the bit; the script
says so or stops.

    python bench/bench_servo_drives.py [--steps 20000] [--repeats 15] [--mode velocity]
"""

from __future__ import annotations

import argparse
import ctypes
import math
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmus.packing import CC, CFLAGS  # noqa: E402
from fmus.plant import realism_values as rv  # noqa: E402
from fmus.plant.build import HERE as PLANT_DIR  # noqa: E402

HARNESS = r"""
#include <string.h>
#include <time.h>
#include "realism/drive.h"
#include "realism/servo_drive.h"

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* joint i from row p + 13 i: K1 K2 K3 T1 T2 hysteresis-loss Jm Tc Bm Kv Tn Kp limit */
static void setup(ServoCoef *c, int mode, double h, int n, double quantum, double fv, double fc,
                  int order, double zeta, const double *p) {
    memset(c, 0, sizeof *c);
    c->mode = mode; c->n = n; c->h = h; c->dt = h / n; c->inv_dt = 1.0 / c->dt; c->inv_n = 1.0 / n;
    for (int i = 0; i < SERVO_NJ; i++, p += 13) {
        ServoJoint *j = &c->j[i];
        gear_setup(&j->gear, p[0], p[1], p[2], p[3], p[4], p[0], 0.5 * p[0] * p[5]);
        j->jm = p[6]; j->tc = p[7]; j->bm = p[8]; j->kv = p[9];
        j->ki_dt = p[10] > 0.0 ? p[9] / p[10] * c->dt : 0.0;
        j->kp = p[11];
        j->quantum = quantum; j->inv_quantum = quantum > 0.0 ? 1.0 / quantum : 0.0;
        j->dt_jm = c->dt / j->jm; j->slip = j->tc * j->dt_jm;
        j->alpha = fv > 0.0 ? 1.0 - exp(-2.0 * M_PI * fv * c->dt) : 1.0;
        servo_current_loop(j, fc, order, zeta, c->dt, drive_expm2);
        j->lo = -p[12]; j->hi = p[12];
    }
}

/* `steps` physics steps, advanced and predicted, each joint alone (side = 0) or side by side
 * (side = 1), in batches of `batch` steps whose times go into t[]; every result into out[]
 * (per step: six kept torques, six predicted, six derivatives) */
__attribute__((visibility("default"))) void run(int side, int mode, double h, int n, double quantum, double fv, double fc, int order,
         double zeta, const double *p, const double *hold, int steps, int batch, double *t,
         double *out) {
    ServoCoef c;
    setup(&c, mode, h, n, quantum, fv, fc, order, zeta, p);
    ServoJointState st[SERVO_NJ];
    memset(st, 0, sizeof st);
    double q[SERVO_NJ], v[SERVO_NJ], cache[SERVO_NJ] = {0};
    unsigned long digest[SERVO_NJ] = {0};
    for (int i = 0; i < SERVO_NJ; i++) { q[i] = 0.0; v[i] = 0.0; servo_hold(&c.j[i], &st[i], 0.0, hold[i]); }
    double t0 = now_s();
    for (int k = 0; k < steps; k++) {
        double cmd[3][SERVO_NJ], a[SERVO_NJ], *o = out + 18 * k;
        for (int i = 0; i < SERVO_NJ; i++) {  /* slow sinusoids, the drives told to follow */
            double w = 2.0 + 0.5 * i, ph = 0.7 * i, tk = k * h;
            a[i] = -0.3 * w * w * sin(w * tk + ph);
            cmd[0][i] = hold[i];
            cmd[1][i] = 0.3 * w * cos(w * (tk + h) + ph);
            cmd[2][i] = 0.3 * sin(w * (tk + h) + ph);
        }
        if (side) {
            servo_substeps_joints(&c, st, cmd, q, v, a, o);
        } else {
            for (int i = 0; i < SERVO_NJ; i++) {
                double c3[3] = {cmd[0][i], cmd[1][i], cmd[2][i]};
                o[i] = servo_substeps(&c, &c.j[i], &st[i], c3, q[i], v[i], a[i]);
            }
        }
        for (int i = 0; i < SERVO_NJ; i++) { v[i] += h * a[i]; q[i] += h * v[i]; }
        if (side) {
            servo_predict_joints(&c, st, cmd, q, v, o + 6, o + 12, cache, digest);
        } else {
            for (int i = 0; i < SERVO_NJ; i++) {
                double c3[3] = {cmd[0][i], cmd[1][i], cmd[2][i]};
                o[6 + i] = servo_predict_joint(&c, &c.j[i], &st[i], c3, q[i], v[i], &o[12 + i],
                                               &cache[i], &digest[i]);
            }
        }
        if ((k + 1) % batch == 0) { double t1 = now_s(); t[k / batch] = t1 - t0; t0 = t1; }
    }
}
"""

MODES = {"torque": 1, "velocity": 2, "position": 3}


def build(folder: Path) -> ctypes.CDLL:
    (folder / "harness.c").write_text(HARNESS)
    so = folder / "harness.so"
    flags = [f for f in CFLAGS if not f.startswith("-W")]
    subprocess.run([CC, *flags, "-D_POSIX_C_SOURCE=199309L", "-o", str(so),
                    str(folder / "harness.c"), f"-I{PLANT_DIR}", "-lm"], check=True)
    return ctypes.CDLL(str(so))


def joint_rows() -> list[float]:
    rows = []
    for i in range(6):
        rows += [rv.GEAR_K1[i], rv.GEAR_K2[i], rv.GEAR_K3[i], rv.GEAR_T1[i], rv.GEAR_T2[i],
                 rv.GEAR_HYSTERESIS_LOSS, rv.MOTOR_INERTIA[i], rv.MOTOR_FRICTION_COULOMB[i],
                 rv.MOTOR_FRICTION_VISCOUS[i], rv.DRIVE_VELOCITY_GAIN[i],
                 rv.DRIVE_VELOCITY_INTEGRAL_TIME[i], rv.DRIVE_POSITION_GAIN[i],
                 rv.TORQUE_LIMIT[i]]
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="physics steps of 1 ms per run")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--mode", choices=list(MODES), default="velocity")
    args = ap.parse_args()
    batch = 500
    steps = args.steps // batch * batch
    D = ctypes.c_double
    P = ctypes.POINTER(D)
    p = (D * 78)(*joint_rows())
    hold = (D * 6)(0.0, 40.0, 25.0, 3.0, 2.0, 0.5)  # N.m: roughly the arm's weight at home
    n = round(1e-3 / rv.DRIVE_PERIOD)
    quantum = 2.0 * math.pi / rv.MOTOR_ENCODER_COUNTS
    with tempfile.TemporaryDirectory() as tmp:
        lib = build(Path(tmp))
        lib.run.argtypes = [ctypes.c_int, ctypes.c_int, D, ctypes.c_int, D, D, D, ctypes.c_int,
                            D, P, P, ctypes.c_int, ctypes.c_int, P, P]
        best = {0: [math.inf] * (steps // batch), 1: [math.inf] * (steps // batch)}
        outs = {}
        for _ in range(args.repeats):
            for side in (0, 1):
                t = (D * (steps // batch))()
                out = (D * (18 * steps))()
                lib.run(side, MODES[args.mode], 1e-3, n, quantum, rv.DRIVE_VELOCITY_FILTER_CUTOFF,
                        rv.TORQUE_BANDWIDTH[0], rv.TORQUE_LOOP_ORDER, rv.TORQUE_LOOP_DAMPING, p,
                        hold, steps, batch, t, out)
                best[side] = [min(a, b) for a, b in zip(best[side], t)]
                outs[side] = bytes(out)
        if outs[0] != outs[1]:
            sys.exit("the joints side by side gave other bits than each joint alone")
    alone, side = (sum(best[s]) / steps * 1e6 for s in (0, 1))
    print(f"six servo drives ({args.mode} mode), {steps} physics steps advanced and predicted, "
          f"fastest batches of {args.repeats} repeats; results identical to the bit")
    print(f"  each joint alone   : {alone:6.2f} us per physics step")
    print(f"  joints side by side: {side:6.2f} us per physics step ({alone / side:.2f}x)")


if __name__ == "__main__":
    main()
