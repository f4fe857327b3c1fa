/* Constraint rows of the joints: Jacobians J (one row per held coordinate, [v, ω] of each
 * body), M⁻¹Jᵀ, position errors C(x) and the soft-constraint coefficients of compliant rows.
 * docs/probe.md §3–4.
 *
 * Rows per joint type (a = body_a, b = body_b or the ground; p_a, p_b the anchor as carried
 * by each body; d = p_a − p_b):
 *   spherical  3: d · e_x, d · e_y, d · e_z
 *   fixed      6: the spherical rows and θ = 2 vec(q_a q_rel0 q_b*) (relative rotation held)
 *   prismatic  5: d · t1, d · t2 with t1, t2 ⊥ the axis (carried by b), θ; + 1 with an axial
 *              spring: d · axis
 *   planar     3: d · n (n the plane normal, world), t1 · (n_a × n), t2 · (n_a × n) with n_a
 *              the normal carried by a. */
#include <math.h>
#include <string.h>

#include "probe/probe_internal.h"
#include "common/quat.h"

int ad_joint_row_count(const ad_joint_def *def)
{
    switch (def->type) {
    case AD_JOINT_SPHERICAL:
        return 3;
    case AD_JOINT_FIXED:
        return 6;
    case AD_JOINT_PRISMATIC:
        return def->axial_stiffness_N_m > 0 ? 6 : 5;
    case AD_JOINT_PLANAR:
        return 3;
    }
    return 0;
}

/* Two unit vectors completing n to a right-handed orthonormal set. */
static void perp_pair(ad_vec3 n, ad_vec3 *t1, ad_vec3 *t2)
{
    ad_vec3 e = fabs(n.x) < 0.6 ? v3(1, 0, 0) : (fabs(n.y) < 0.6 ? v3(0, 1, 0) : v3(0, 0, 1));
    *t1 = v3_unit(v3_cross(n, e));
    *t2 = v3_cross(n, *t1);
}

void ad_joint_init(ad_rjoint *j, const ad_joint_def *def, const ad_rbody *bodies)
{
    memset(j, 0, sizeof *j);
    j->def = *def;
    j->def.axis = v3_unit(def->axis);
    const ad_rbody *a = &bodies[def->body_a];
    const ad_rbody *b = def->body_b >= 0 ? &bodies[def->body_b] : NULL;
    ad_quat qb = b ? b->q : quat_identity();
    j->ra_local = quat_rotate_inv(a->q, v3_sub(def->anchor_m, a->x));
    j->rb_local = b ? quat_rotate_inv(b->q, v3_sub(def->anchor_m, b->x)) : def->anchor_m;
    if (def->type == AD_JOINT_PRISMATIC || def->type == AD_JOINT_PLANAR) {
        j->axis_b = quat_rotate_inv(qb, j->def.axis);
        perp_pair(j->axis_b, &j->t1_b, &j->t2_b);
        j->axis_a = quat_rotate_inv(a->q, j->def.axis);
    }
    j->q_rel0 = quat_mul(quat_conj(a->q), qb);
}

static void set6(double *dst, ad_vec3 lin, ad_vec3 ang)
{
    dst[0] = lin.x;
    dst[1] = lin.y;
    dst[2] = lin.z;
    dst[3] = ang.x;
    dst[4] = ang.y;
    dst[5] = ang.z;
}

/* Translational row along the world unit vector t: d/dt (t·d) = t·(v_a + ω_a × r_a)
 * − t·v_b − ω_b·(lever_b × t), lever_b from b's centre of mass (docs/probe.md §3). */
static void trans_row(ad_row *r, ad_vec3 t, double err, ad_vec3 ra, ad_vec3 lever_b)
{
    set6(r->ja, t, v3_cross(ra, t));
    set6(r->jb, v3_scale(t, -1), v3_scale(v3_cross(lever_b, t), -1));
    r->err = err;
}

/* The three rows of θ = 2 vec(q_e), q_e = q_a q_rel0 q_b* (w ≥ 0): dθ/dt = (w I − [v]×) ω_a
 * − (w I + [v]×) ω_b, v = vec(q_e). */
static void rot_rows(ad_row *r, ad_quat qa, ad_quat qrel0, ad_quat qb)
{
    ad_quat qe = quat_mul(quat_mul(qa, qrel0), quat_conj(qb));
    if (qe.w < 0)
        qe = quat(-qe.w, -qe.x, -qe.y, -qe.z);
    const double w = qe.w, v[3] = {qe.x, qe.y, qe.z};
    /* [v]× row-major */
    const double vx[9] = {0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0};
    for (int i = 0; i < 3; i++) {
        double *ja = r[i].ja, *jb = r[i].jb;
        ja[0] = ja[1] = ja[2] = jb[0] = jb[1] = jb[2] = 0;
        for (int c = 0; c < 3; c++) {
            double id = i == c ? w : 0;
            ja[3 + c] = id - vx[3 * i + c];
            jb[3 + c] = -(id + vx[3 * i + c]);
        }
        r[i].err = 2.0 * v[i];
    }
}

static void joint_rows(ad_probe *p, const ad_rjoint *j)
{
    ad_row *r = &p->row[j->first_row];
    const ad_joint_def *def = &j->def;
    const ad_rbody *a = &p->body[def->body_a];
    const ad_rbody *b = def->body_b >= 0 ? &p->body[def->body_b] : NULL;
    ad_quat qb = b ? b->q : quat_identity();
    ad_vec3 xb = b ? b->x : v3(0, 0, 0);
    ad_vec3 ra = quat_rotate(a->q, j->ra_local);
    ad_vec3 pa = v3_add(a->x, ra);
    ad_vec3 pb = b ? v3_add(b->x, quat_rotate(b->q, j->rb_local)) : j->rb_local;
    ad_vec3 d = v3_sub(pa, pb);
    switch (def->type) {
    case AD_JOINT_SPHERICAL:
    case AD_JOINT_FIXED: {
        const ad_vec3 e[3] = {v3(1, 0, 0), v3(0, 1, 0), v3(0, 0, 1)};
        for (int k = 0; k < 3; k++)
            trans_row(&r[k], e[k], v3_dot(d, e[k]), ra, v3_sub(pb, xb));
        if (def->type == AD_JOINT_FIXED)
            rot_rows(&r[3], a->q, j->q_rel0, qb);
        break;
    }
    case AD_JOINT_PRISMATIC: {
        /* the directions turn with b: the exact lever of b is p_a − x_b */
        ad_vec3 t1 = quat_rotate(qb, j->t1_b), t2 = quat_rotate(qb, j->t2_b);
        ad_vec3 lever = v3_sub(pa, xb);
        trans_row(&r[0], t1, v3_dot(d, t1), ra, lever);
        trans_row(&r[1], t2, v3_dot(d, t2), ra, lever);
        rot_rows(&r[2], a->q, j->q_rel0, qb);
        if (j->n_rows == 6) {
            ad_vec3 ax = quat_rotate(qb, j->axis_b);
            trans_row(&r[5], ax, v3_dot(d, ax), ra, lever);
        }
        break;
    }
    case AD_JOINT_PLANAR: {
        ad_vec3 n = j->axis_b; /* world: b is the ground */
        trans_row(&r[0], n, v3_dot(d, n), ra, v3(0, 0, 0));
        ad_vec3 na = quat_rotate(a->q, j->axis_a);
        ad_vec3 tilt = v3_cross(na, n);
        const ad_vec3 t[2] = {j->t1_b, j->t2_b};
        for (int k = 0; k < 2; k++) {
            /* d/dt t·(n_a × n) = ω_a · (n_a × (n × t)) */
            set6(r[1 + k].ja, v3(0, 0, 0), v3_cross(na, v3_cross(n, t[k])));
            set6(r[1 + k].jb, v3(0, 0, 0), v3(0, 0, 0));
            r[1 + k].err = v3_dot(t[k], tilt);
        }
        break;
    }
    }
}

static void apply_minv(double *w, const double *jrow, double inv_m, const double inv_i[9])
{
    for (int k = 0; k < 3; k++)
        w[k] = inv_m * jrow[k];
    for (int k = 0; k < 3; k++)
        w[3 + k] = inv_i[3 * k] * jrow[3] + inv_i[3 * k + 1] * jrow[4] + inv_i[3 * k + 2] * jrow[5];
}

void ad_rows_errors(ad_probe *p)
{
    for (int k = 0; k < p->n_joints; k++)
        joint_rows(p, &p->joint[k]);
}

void ad_rows_build(ad_probe *p)
{
    double inv_i[AD_MAX_BODIES][9];
    for (int b = 0; b < p->n_bodies; b++)
        ad_rbody_inv_inertia(&p->body[b], inv_i[b]);
    ad_rows_errors(p);
    for (int i = 0; i < p->n_rows; i++) {
        ad_row *r = &p->row[i];
        apply_minv(r->wa, r->ja, p->body[r->ba].inv_mass, inv_i[r->ba]);
        if (r->bb >= 0)
            apply_minv(r->wb, r->jb, p->body[r->bb].inv_mass, inv_i[r->bb]);
        else
            memset(r->wb, 0, sizeof r->wb);
    }
}

/* Soft constraint (Catto, "Soft Constraints", GDC 2011; ODE's ERP/CFM): the row force
 * f = −k C(t+h) − c Ċ with C(t+h) ≈ C + h Ċ, applied as an impulse over the kick hk, gives
 * J u + γ λ + bias = 0 with γ = 1/(hk (c + h k)) and bias = k C/(c + h k) (= β C/h with
 * β = h k/(c + h k)); for hk = h these are the usual γ, β. A static force F deflects F/k. */
void ad_rows_soft(ad_probe *p, double h, double hk)
{
    for (int i = 0; i < p->n_rows; i++) {
        ad_row *r = &p->row[i];
        if (r->k > 0) {
            double s = r->c + h * r->k;
            r->gamma = 1.0 / (hk * s);
            r->bias = r->k * r->err / s;
        } else {
            r->gamma = 0;
            r->bias = 0;
        }
    }
}
