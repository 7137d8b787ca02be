/* Link masses scaled at initialisation (parameter arm_mass_scale[1..6]): link k's body mass
 * and principal inertia times one factor, so its centre of mass and inertia axes stay where the
 * MJCF puts them. A factor of exactly 1 leaves the model's numbers as they are (x * 1.0 == x).
 *
 * The compile-time constants MuJoCo derived from the nominal masses (body_invweight0, with
 * which the contact's physical stiffness is mapped to solref, and the dof_invweight0 of the
 * constraint regulariser) are not recomputed on purpose: the contact's stiffness in N/m then
 * stays the material's, whatever the arm weighs. */
#ifndef LINK_MASS_H
#define LINK_MASS_H

#include <mujoco/mujoco.h>
#include <stdio.h>

#define LINK_MASS_N 6

typedef struct {
    int body[LINK_MASS_N];             /* body ids of link1..link6 */
    double mass0[LINK_MASS_N];         /* kg, as in the MJCF */
    double inertia0[LINK_MASS_N][3];   /* kg m^2, principal, as in the MJCF */
} LinkMass;

/* the nominal masses of bodies link1..link6; 0 when the model lacks one */
static int link_mass_load(LinkMass *lm, const mjModel *m) {
    for (int k = 0; k < LINK_MASS_N; k++) {
        char name[16];
        snprintf(name, sizeof name, "link%d", k + 1);
        int b = mj_name2id(m, mjOBJ_BODY, name);
        if (b < 0) return 0;
        lm->body[k] = b;
        lm->mass0[k] = m->body_mass[b];
        for (int i = 0; i < 3; i++) lm->inertia0[k][i] = m->body_inertia[3 * b + i];
    }
    return 1;
}

/* body_mass and body_inertia of the links = nominal x scale[k] (scale > 0, checked before) */
static void link_mass_apply(const LinkMass *lm, mjModel *m, const double scale[LINK_MASS_N]) {
    for (int k = 0; k < LINK_MASS_N; k++) {
        int b = lm->body[k];
        m->body_mass[b] = lm->mass0[k] * scale[k];
        for (int i = 0; i < 3; i++) m->body_inertia[3 * b + i] = lm->inertia0[k][i] * scale[k];
    }
}

#endif
