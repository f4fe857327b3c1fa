/* ad_probe: bodies and joints (include/anchordem/probe.h, "bodies and joints"), the step
 * and the internal functions the coupler (couple.c) drives it with. docs/probe.md.
 *
 * One step of h (ad_probe_advance):
 *   1. kick: v += hk F/m, L += hk τ with hk = (h_prev + h)/2 (h/2 on the first step, so the
 *      state is the half-step velocity of a leapfrog / velocity Verlet scheme);
 *   2. joints: (J M⁻¹ Jᵀ + Γ) λ = −(J u + bias), u += M⁻¹ Jᵀ λ (impulses λ);
 *   3. drift: x += h v, free rotation with L (rigid_body.c);
 *   4. projection of the rigid rows back onto C(x) = 0 (Newton steps with the same matrix
 *      rebuilt at the new pose), so rigid joints do not drift. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "probe/probe_internal.h"
#include "common/quat.h"

/* Projection: stop when every rigid row's |C| is below this (m or rad), at most this many
 * Newton steps per time step. */
#define AD_PROJ_TOL 1e-13
#define AD_PROJ_ITER 4

ad_body_def ad_body_def_default(void)
{
    ad_body_def d;
    memset(&d, 0, sizeof d);
    d.mass_kg = 1.0;
    d.inertia_kg_m2[0] = d.inertia_kg_m2[4] = d.inertia_kg_m2[8] = 1.0;
    d.orientation = quat_identity();
    return d;
}

ad_joint_def ad_joint_def_default(void)
{
    ad_joint_def d;
    memset(&d, 0, sizeof d);
    d.type = AD_JOINT_SPHERICAL;
    d.body_a = 0;
    d.body_b = -1;
    d.axis = v3(0, 0, 1);
    return d;
}

ad_status ad_probe_create(ad_probe **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "probe: out is NULL");
    *out = NULL;
    ad_probe *p = calloc(1, sizeof *p);
    if (!p)
        return ad_fail(NULL, AD_ERR_NOMEM, "probe: no memory for the probe");
    *out = p;
    return AD_OK;
}

void ad_probe_destroy(ad_probe *p)
{
    if (!p)
        return;
    if (p->ext && p->ext_free)
        p->ext_free(p->ext);
    ad_joint_solver_free(p->solver);
    free(p);
}

ad_status ad_probe_clone(const ad_probe *p, ad_probe **out)
{
    if (!p || !out)
        return ad_fail(NULL, AD_ERR_NULL, "probe: clone of a NULL probe or to a NULL out");
    *out = NULL;
    ad_probe *c = malloc(sizeof *c);
    if (!c)
        return ad_fail(NULL, AD_ERR_NOMEM, "probe: no memory for the clone");
    memcpy(c, p, sizeof *c);
    c->solver = NULL; /* analysed again on the clone's first step (deterministic) */
    c->ext = NULL;
    c->attached = 0;
    c->stepped = 0; /* joints may be added to a clone (a rig's planar joint after insertion) */
    if (p->ext && p->ext_clone && p->ext_clone(p->ext, &c->ext) != 0) {
        free(c);
        return ad_fail(NULL, AD_ERR_NOMEM, "probe: no memory for the clone's coupling data");
    }
    *out = c;
    return AD_OK;
}

const char *ad_probe_errmsg(const ad_probe *p) { return p ? p->err.msg : ""; }

ad_errbuf *ad_probe_err(ad_probe *p) { return &p->err; }

ad_status ad_probe_add_body(ad_probe *p, const ad_body_def *def, int *body)
{
    if (!p || !def)
        return ad_fail(p ? &p->err : NULL, AD_ERR_NULL, "probe: add_body with a NULL probe or def");
    if (p->stepped || p->attached)
        return ad_fail(&p->err, AD_ERR_STATE,
                       "probe: add_body after the probe was stepped or attached to a bed");
    if (p->n_bodies >= AD_MAX_BODIES)
        return ad_fail(&p->err, AD_ERR_CAPACITY, "probe: body %d; at most AD_MAX_BODIES = %d",
                       p->n_bodies, AD_MAX_BODIES);
    ad_rbody b;
    AD_TRY(ad_rbody_init(&b, def, &p->err));
    p->body[p->n_bodies] = b;
    if (body)
        *body = p->n_bodies;
    p->n_bodies++;
    return AD_OK;
}

static int nonneg_finite(double x) { return x >= 0 && isfinite(x); }

ad_status ad_probe_add_joint(ad_probe *p, const ad_joint_def *def, int *joint)
{
    if (!p || !def)
        return ad_fail(p ? &p->err : NULL, AD_ERR_NULL, "probe: add_joint with a NULL probe or def");
    if (p->stepped)
        return ad_fail(&p->err, AD_ERR_STATE, "probe: add_joint after the probe was stepped");
    if (p->n_joints >= AD_MAX_JOINTS)
        return ad_fail(&p->err, AD_ERR_CAPACITY, "probe: joint %d; at most AD_MAX_JOINTS = %d",
                       p->n_joints, AD_MAX_JOINTS);
    if (def->type < AD_JOINT_SPHERICAL || def->type > AD_JOINT_PLANAR)
        return ad_fail(&p->err, AD_ERR_INVALID,
                       "probe: joint type = %d; must be AD_JOINT_SPHERICAL (1) .. AD_JOINT_PLANAR (4)",
                       (int)def->type);
    if (def->body_a < 0 || def->body_a >= p->n_bodies)
        return ad_fail(&p->err, AD_ERR_INVALID, "probe: joint body_a = %d; must be in 0..%d",
                       def->body_a, p->n_bodies - 1);
    if (def->body_b < -1 || def->body_b >= p->n_bodies)
        return ad_fail(&p->err, AD_ERR_INVALID,
                       "probe: joint body_b = %d; must be -1 (ground) or in 0..%d", def->body_b,
                       p->n_bodies - 1);
    if (def->body_a == def->body_b)
        return ad_fail(&p->err, AD_ERR_INVALID,
                       "probe: joint body_a = body_b = %d; a joint needs two different bodies",
                       def->body_a);
    if (def->type == AD_JOINT_PLANAR && def->body_b != -1)
        return ad_fail(&p->err, AD_ERR_INVALID,
                       "probe: planar joint body_b = %d; must be -1 (the ground)", def->body_b);
    if (!v3_isfinite(def->anchor_m))
        return ad_fail(&p->err, AD_ERR_INVALID, "probe: joint anchor_m must be finite");
    if ((def->type == AD_JOINT_PRISMATIC || def->type == AD_JOINT_PLANAR) &&
        (!v3_isfinite(def->axis) || !(v3_norm(def->axis) > 1e-12)))
        return ad_fail(&p->err, AD_ERR_INVALID,
                       "probe: joint axis = (%g, %g, %g); must be finite and non-zero",
                       def->axis.x, def->axis.y, def->axis.z);
    const struct {
        const char *name;
        double v;
    } c[] = {{"stiffness_N_m", def->stiffness_N_m},
             {"damping_N_s_m", def->damping_N_s_m},
             {"rot_stiffness_Nm_rad", def->rot_stiffness_Nm_rad},
             {"rot_damping_Nm_s_rad", def->rot_damping_Nm_s_rad},
             {"axial_stiffness_N_m", def->axial_stiffness_N_m},
             {"axial_damping_N_s_m", def->axial_damping_N_s_m}};
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++)
        if (!nonneg_finite(c[k].v))
            return ad_fail(&p->err, AD_ERR_INVALID, "probe: joint %s = %g; must be finite and >= 0",
                           c[k].name, c[k].v);
    int nr = ad_joint_row_count(def);
    if (p->n_rows + nr > AD_MAX_ROWS)
        return ad_fail(&p->err, AD_ERR_CAPACITY, "probe: %d constraint rows; at most %d",
                       p->n_rows + nr, AD_MAX_ROWS);

    /* a solver set up by a failed first step or by solve_check has a stale pattern */
    ad_joint_solver_free(p->solver);
    p->solver = NULL;
    ad_rjoint *j = &p->joint[p->n_joints];
    ad_joint_init(j, def, p->body);
    j->first_row = p->n_rows;
    j->n_rows = nr;
    /* rows: translational first, then rotational, then the axial spring */
    int n_trans = def->type == AD_JOINT_PRISMATIC ? 2 : (def->type == AD_JOINT_PLANAR ? 1 : 3);
    for (int k = 0; k < nr; k++) {
        ad_row *r = &p->row[p->n_rows + k];
        memset(r, 0, sizeof *r);
        r->joint = p->n_joints;
        r->ba = def->body_a;
        r->bb = def->body_b;
        if (def->type == AD_JOINT_PRISMATIC && k == 5) {
            r->k = def->axial_stiffness_N_m;
            r->c = def->axial_damping_N_s_m;
        } else if (k < n_trans) {
            r->k = def->stiffness_N_m;
            r->c = def->damping_N_s_m;
        } else {
            r->k = def->rot_stiffness_Nm_rad;
            r->c = def->rot_damping_Nm_s_rad;
        }
        if (!(r->k > 0))
            r->k = r->c = 0; /* rigid row */
    }
    p->n_rows += nr;
    if (joint)
        *joint = p->n_joints;
    p->n_joints++;
    return AD_OK;
}

int ad_probe_body_count(const ad_probe *p) { return p ? p->n_bodies : 0; }
int ad_probe_joint_count(const ad_probe *p) { return p ? p->n_joints : 0; }

ad_status ad_probe_set_gravity(ad_probe *p, ad_vec3 g)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "probe: set_gravity with a NULL probe");
    if (!v3_isfinite(g))
        return ad_fail(&p->err, AD_ERR_INVALID, "probe: gravity_m_s2 must be finite");
    p->gravity = g;
    return AD_OK;
}

static ad_status check_body(const ad_probe *p, int body, const char *what)
{
    if (body < 0 || body >= p->n_bodies)
        return ad_fail((ad_errbuf *)&p->err, AD_ERR_INVALID, "probe: %s body = %d; must be in 0..%d",
                       what, body, p->n_bodies - 1);
    return AD_OK;
}

ad_status ad_probe_set_body_load(ad_probe *p, int body, ad_vec3 force_N, ad_vec3 torque_Nm)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "probe: set_body_load with a NULL probe");
    AD_TRY(check_body(p, body, "set_body_load"));
    if (!v3_isfinite(force_N) || !v3_isfinite(torque_Nm))
        return ad_fail(&p->err, AD_ERR_INVALID, "probe: body load of body %d must be finite", body);
    p->body[body].force = force_N;
    p->body[body].torque = torque_Nm;
    return AD_OK;
}

void ad_probe_set_contact_load(ad_probe *p, int body, ad_vec3 force_N, ad_vec3 torque_about_com_Nm)
{
    p->body[body].contact_force = force_N;
    p->body[body].contact_torque = torque_about_com_Nm;
}

static double row_dot_u(const ad_row *r, const ad_vec3 *w, const ad_rbody *bodies)
{
    const ad_rbody *a = &bodies[r->ba];
    ad_vec3 wa = w[r->ba];
    double u = r->ja[0] * a->v.x + r->ja[1] * a->v.y + r->ja[2] * a->v.z + r->ja[3] * wa.x +
               r->ja[4] * wa.y + r->ja[5] * wa.z;
    if (r->bb >= 0) {
        const ad_rbody *b = &bodies[r->bb];
        ad_vec3 wb = w[r->bb];
        u += r->jb[0] * b->v.x + r->jb[1] * b->v.y + r->jb[2] * b->v.z + r->jb[3] * wb.x +
             r->jb[4] * wb.y + r->jb[5] * wb.z;
    }
    return u;
}

/* Impulse λ on row r: Δv = M⁻¹Jᵀλ (linear part), ΔL = J_ωᵀ λ. */
static void apply_impulse(ad_rbody *bodies, const ad_row *r, double lam)
{
    ad_rbody *a = &bodies[r->ba];
    a->v = v3_add(a->v, v3(r->wa[0] * lam, r->wa[1] * lam, r->wa[2] * lam));
    a->L = v3_add(a->L, v3(r->ja[3] * lam, r->ja[4] * lam, r->ja[5] * lam));
    if (r->bb >= 0) {
        ad_rbody *b = &bodies[r->bb];
        b->v = v3_add(b->v, v3(r->wb[0] * lam, r->wb[1] * lam, r->wb[2] * lam));
        b->L = v3_add(b->L, v3(r->jb[3] * lam, r->jb[4] * lam, r->jb[5] * lam));
    }
}

/* Position change of a Newton projection step Δ on row r: δx = (M⁻¹Jᵀ)_v Δ, δθ = (M⁻¹Jᵀ)_ω Δ;
 * accumulated into dx, dth (world). */
static void add_correction(ad_vec3 *dx, ad_vec3 *dth, const ad_row *r, double del)
{
    dx[r->ba] = v3_add(dx[r->ba], v3(r->wa[0] * del, r->wa[1] * del, r->wa[2] * del));
    dth[r->ba] = v3_add(dth[r->ba], v3(r->wa[3] * del, r->wa[4] * del, r->wa[5] * del));
    if (r->bb >= 0) {
        dx[r->bb] = v3_add(dx[r->bb], v3(r->wb[0] * del, r->wb[1] * del, r->wb[2] * del));
        dth[r->bb] = v3_add(dth[r->bb], v3(r->wb[3] * del, r->wb[4] * del, r->wb[5] * del));
    }
}

static ad_status project(ad_probe *p)
{
    int any_rigid = 0;
    for (int i = 0; i < p->n_rows; i++)
        any_rigid |= p->row[i].k == 0;
    if (!any_rigid)
        return AD_OK;
    double del[AD_MAX_ROWS];
    ad_vec3 dx[AD_MAX_BODIES], dth[AD_MAX_BODIES];
    for (int it = 0; it < AD_PROJ_ITER; it++) {
        ad_rows_build(p);
        double emax = 0;
        for (int i = 0; i < p->n_rows; i++) {
            ad_row *r = &p->row[i];
            r->rhs = r->k == 0 ? -r->err : 0.0;
            if (r->k == 0)
                emax = fmax(emax, fabs(r->err));
        }
        if (emax <= AD_PROJ_TOL)
            break;
        AD_TRY(ad_joint_factor(p));
        AD_TRY(ad_joint_solve(p, del));
        for (int b = 0; b < p->n_bodies; b++)
            dx[b] = dth[b] = v3(0, 0, 0);
        for (int i = 0; i < p->n_rows; i++)
            add_correction(dx, dth, &p->row[i], del[i]);
        for (int b = 0; b < p->n_bodies; b++) {
            ad_rbody *bd = &p->body[b];
            bd->x = v3_add(bd->x, dx[b]);
            bd->q = quat_normalize(quat_mul(quat_from_rotvec(dth[b]), bd->q));
        }
    }
    return AD_OK;
}

static ad_status advance(ad_probe *p, double h, ad_vec3 *react_f, ad_vec3 *react_t)
{
    const double hk = p->h_prev > 0 ? 0.5 * (p->h_prev + h) : 0.5 * h;
    /* 1. kick */
    for (int b = 0; b < p->n_bodies; b++) {
        ad_rbody *bd = &p->body[b];
        ad_vec3 f = v3_add(v3_add(v3_scale(p->gravity, bd->mass), bd->force), bd->contact_force);
        ad_vec3 t = v3_add(bd->torque, bd->contact_torque);
        bd->v = v3_add(bd->v, v3_scale(f, hk * bd->inv_mass));
        bd->L = v3_add(bd->L, v3_scale(t, hk));
    }
    /* 2. joint impulses */
    if (p->n_rows > 0) {
        double lam[AD_MAX_ROWS];
        ad_vec3 w[AD_MAX_BODIES];
        ad_rows_build(p);
        ad_rows_soft(p, h, hk);
        for (int b = 0; b < p->n_bodies; b++)
            w[b] = ad_rbody_omega(&p->body[b]);
        for (int i = 0; i < p->n_rows; i++) {
            ad_row *r = &p->row[i];
            r->rhs = -(row_dot_u(r, w, p->body) + r->bias);
        }
        AD_TRY(ad_joint_factor(p));
        AD_TRY(ad_joint_solve(p, lam));
        for (int i = 0; i < p->n_rows; i++) {
            p->row[i].lambda = lam[i];
            apply_impulse(p->body, &p->row[i], lam[i]);
        }
        /* reactions: force and torque on body_a, λ/hk through its Jacobian */
        for (int k = 0; k < p->n_joints; k++) {
            const ad_rjoint *j = &p->joint[k];
            ad_vec3 f = v3(0, 0, 0), t = v3(0, 0, 0);
            for (int i = j->first_row; i < j->first_row + j->n_rows; i++) {
                const ad_row *r = &p->row[i];
                double s = lam[i] / hk;
                f = v3_add(f, v3(r->ja[0] * s, r->ja[1] * s, r->ja[2] * s));
                t = v3_add(t, v3(r->ja[3] * s, r->ja[4] * s, r->ja[5] * s));
            }
            react_f[k] = f;
            react_t[k] = t;
        }
    }
    /* 3. drift */
    for (int b = 0; b < p->n_bodies; b++)
        ad_rbody_drift(&p->body[b], h);
    /* 4. projection */
    if (p->n_rows > 0)
        AD_TRY(project(p));
    for (int b = 0; b < p->n_bodies; b++) {
        const ad_rbody *bd = &p->body[b];
        if (!v3_isfinite(bd->x) || !v3_isfinite(bd->v) || !v3_isfinite(bd->L) || !quat_isfinite(bd->q))
            return ad_fail(&p->err, AD_ERR_DIVERGED, "probe: body %d has a non-finite state", b);
    }
    p->h_prev = h;
    p->h_kick = hk;
    return AD_OK;
}

ad_status ad_probe_advance(ad_probe *p, double dt)
{
    ad_vec3 react_f[AD_MAX_JOINTS], react_t[AD_MAX_JOINTS];
    memcpy(p->backup, p->body, (size_t)p->n_bodies * sizeof p->body[0]);
    ad_status st = advance(p, dt, react_f, react_t);
    if (st != AD_OK) {
        memcpy(p->body, p->backup, (size_t)p->n_bodies * sizeof p->body[0]);
        return st;
    }
    for (int k = 0; k < p->n_joints; k++) {
        p->joint[k].react_f = react_f[k];
        p->joint[k].react_t = react_t[k];
    }
    p->stepped = 1;
    for (int b = 0; b < p->n_bodies; b++)
        p->body[b].contact_force = p->body[b].contact_torque = v3(0, 0, 0);
    return AD_OK;
}

ad_status ad_probe_step(ad_probe *p, double dt_s, long n_steps)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "probe: step with a NULL probe");
    if (p->attached)
        return ad_fail(&p->err, AD_ERR_STATE,
                       "probe: step of a probe attached to a bed; ad_bed_step drives it");
    if (!(dt_s > 0) || !isfinite(dt_s))
        return ad_fail(&p->err, AD_ERR_INVALID, "probe: step dt_s = %g; must be finite and > 0", dt_s);
    if (n_steps < 0)
        return ad_fail(&p->err, AD_ERR_INVALID, "probe: step n_steps = %ld; must be >= 0", n_steps);
    for (long k = 0; k < n_steps; k++)
        AD_TRY(ad_probe_advance(p, dt_s));
    return AD_OK;
}

void ad_probe_body_set_pose(ad_probe *p, int body, ad_vec3 com, ad_quat q)
{
    ad_rbody *b = &p->body[body];
    b->x = com;
    b->q = q;
    b->v = v3(0, 0, 0);
    b->L = v3(0, 0, 0);
}

void ad_probe_joint_rebase(ad_probe *p, int joint)
{
    ad_rjoint *j = &p->joint[joint];
    const ad_rbody *a = &p->body[j->def.body_a];
    ad_joint_def d = j->def;
    /* the joint's point as carried by body_a now (for the ground, the world point) */
    d.anchor_m = v3_add(a->x, quat_rotate(a->q, j->ra_local));
    const int first = j->first_row, n = j->n_rows;
    ad_joint_init(j, &d, p->body);
    j->first_row = first;
    j->n_rows = n;
}

void ad_probe_body_pose(const ad_probe *p, int body, ad_vec3 *com, ad_quat *q)
{
    if (com)
        *com = p->body[body].x;
    if (q)
        *q = p->body[body].q;
}

void ad_probe_body_velocity(const ad_probe *p, int body, ad_vec3 *v, ad_vec3 *w)
{
    if (v)
        *v = p->body[body].v;
    if (w)
        *w = ad_rbody_omega(&p->body[body]);
}

ad_status ad_probe_body_state(const ad_probe *p, int body, ad_body_state *out)
{
    if (!p || !out)
        return ad_fail(NULL, AD_ERR_NULL, "probe: body_state with a NULL probe or out");
    AD_TRY(check_body(p, body, "body_state"));
    const ad_rbody *b = &p->body[body];
    out->position_m = b->x;
    out->orientation = b->q;
    out->velocity_m_s = b->v;
    out->angular_velocity_rad_s = ad_rbody_omega(b);
    out->angular_momentum_kg_m2_s = b->L;
    return AD_OK;
}

double ad_probe_kinetic_energy(const ad_probe *p)
{
    if (!p)
        return 0;
    double e = 0;
    for (int b = 0; b < p->n_bodies; b++)
        e += ad_rbody_kinetic_energy(&p->body[b]);
    return e;
}

ad_status ad_probe_joint_reaction(const ad_probe *p, int joint, ad_vec3 *force_N, ad_vec3 *torque_Nm)
{
    if (!p || !force_N || !torque_Nm)
        return ad_fail(NULL, AD_ERR_NULL, "probe: joint_reaction with a NULL argument");
    if (joint < 0 || joint >= p->n_joints)
        return ad_fail((ad_errbuf *)&p->err, AD_ERR_INVALID,
                       "probe: joint_reaction joint = %d; must be in 0..%d", joint, p->n_joints - 1);
    *force_N = p->joint[joint].react_f;
    *torque_Nm = p->joint[joint].react_t;
    return AD_OK;
}
