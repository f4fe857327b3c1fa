/* The probe's part of a checkpoint (docs/checkpoints.md): bodies (constants and leapfrog
 * state, body loads, pending contact loads), joints (frames, reactions), constraint rows
 * (Jacobians, soft coefficients, the last impulses), the step lengths, and the coupling
 * (shapes with their bed wall indices, held, the builder's parts). Not saved: the CHOLMOD
 * workspace (analysed again on the first step: same pattern, same factors), the restore
 * copy of a failed step, the load function (a function pointer: the caller sets it again).
 * A probe is read together with its bed and attached to it again. */
#include <math.h>
#include <string.h>

#include "bed/mesh.h"
#include "common/quat.h"
#include "common/vec3.h"
#include "probe/couple.h"
#include "probe/probe_internal.h"
#include "record/checkpoint_io.h"

#define BODY_BYTES (2 * 8 + 3 * 8 + 3 * 24 + 24 + 32 + 6 * 24)
#define JOINT_BYTES (4 + 8 + 24 + 24 + 6 * 8 + 8 + 6 * 24 + 32 + 2 * 24)
#define ROW_BYTES (12 + 24 * 8 + 7 * 8)
#define SHAPE_BYTES (4 + 4 + 4 + 8 + 8 + 4 + 8 + 8 + 8 + 24 + 24 + 32 + 4)

static void io_body(ad_ck *c, ad_rbody *b)
{
    ad_ck_f64(c, &b->mass);
    ad_ck_f64(c, &b->inv_mass);
    ad_ck_f64v(c, b->inertia_p, 3);
    for (int k = 0; k < 3; k++)
        ad_ck_vec3(c, &b->axis_p[k]);
    ad_ck_vec3(c, &b->x);
    ad_ck_quat(c, &b->q);
    ad_ck_vec3(c, &b->v);
    ad_ck_vec3(c, &b->L);
    ad_ck_vec3(c, &b->force);
    ad_ck_vec3(c, &b->torque);
    ad_ck_vec3(c, &b->contact_force);
    ad_ck_vec3(c, &b->contact_torque);
}

static void io_joint_def(ad_ck *c, ad_joint_def *d)
{
    ad_ck_enum(c, d->type);
    ad_ck_int(c, &d->body_a);
    ad_ck_int(c, &d->body_b);
    ad_ck_vec3(c, &d->anchor_m);
    ad_ck_vec3(c, &d->axis);
    ad_ck_f64(c, &d->stiffness_N_m);
    ad_ck_f64(c, &d->damping_N_s_m);
    ad_ck_f64(c, &d->rot_stiffness_Nm_rad);
    ad_ck_f64(c, &d->rot_damping_Nm_s_rad);
    ad_ck_f64(c, &d->axial_stiffness_N_m);
    ad_ck_f64(c, &d->axial_damping_N_s_m);
}

static void io_joint(ad_ck *c, ad_rjoint *j)
{
    io_joint_def(c, &j->def);
    ad_ck_int(c, &j->first_row);
    ad_ck_int(c, &j->n_rows);
    ad_ck_vec3(c, &j->ra_local);
    ad_ck_vec3(c, &j->rb_local);
    ad_ck_vec3(c, &j->axis_b);
    ad_ck_vec3(c, &j->t1_b);
    ad_ck_vec3(c, &j->t2_b);
    ad_ck_vec3(c, &j->axis_a);
    ad_ck_quat(c, &j->q_rel0);
    ad_ck_vec3(c, &j->react_f);
    ad_ck_vec3(c, &j->react_t);
}

static void io_row(ad_ck *c, ad_row *r)
{
    ad_ck_int(c, &r->joint);
    ad_ck_int(c, &r->ba);
    ad_ck_int(c, &r->bb);
    ad_ck_f64v(c, r->ja, 6);
    ad_ck_f64v(c, r->jb, 6);
    ad_ck_f64v(c, r->wa, 6);
    ad_ck_f64v(c, r->wb, 6);
    ad_ck_f64(c, &r->err);
    ad_ck_f64(c, &r->k);
    ad_ck_f64(c, &r->c);
    ad_ck_f64(c, &r->gamma);
    ad_ck_f64(c, &r->bias);
    ad_ck_f64(c, &r->rhs);
    ad_ck_f64(c, &r->lambda);
}

static void io_shape(ad_ck *c, ad_probe_shape *s)
{
    ad_ck_int(c, &s->body);
    ad_ck_shape_def(c, &s->def);
    ad_ck_vec3(c, &s->offset);
    ad_ck_quat(c, &s->orientation);
    ad_ck_int(c, &s->wall);
}

static void io_parts(ad_ck *c, ad_probe_parts *pt)
{
    ad_ck_int(c, &pt->legs);
    ad_ck_int(c, &pt->body);
    ad_ck_int(c, &pt->body_shape);
    for (int k = 0; k < AD_MAX_LEGS; k++) {
        ad_ck_int(c, &pt->footpad_body[k]);
        ad_ck_int(c, &pt->footpad_shape[k]);
        ad_ck_int(c, &pt->footpad_joint[k]);
        ad_ck_int(c, &pt->anchor_body[k]);
        ad_ck_int(c, &pt->anchor_shape[k]);
        ad_ck_int(c, &pt->anchor_joint[k]);
        ad_ck_vec3(c, &pt->leg_direction[k]);
        ad_ck_vec3(c, &pt->anchor_entry_m[k]);
        ad_ck_vec3(c, &pt->anchor_axis[k]);
        ad_ck_vec3(c, &pt->anchor_tip_body_m[k]);
    }
    ad_ck_f64(c, &pt->anchor_depth_m);
    ad_ck_f64(c, &pt->surface_z_m);
    ad_ck_f64(c, &pt->total_mass_kg);
}

/* Everything after the three counts, for a probe whose counts are set. */
static void io_probe(ad_ck *c, ad_probe *p, ad_probe_couple *cp)
{
    for (int k = 0; k < p->n_bodies; k++)
        io_body(c, &p->body[k]);
    for (int k = 0; k < p->n_joints; k++)
        io_joint(c, &p->joint[k]);
    for (int k = 0; k < p->n_rows; k++)
        io_row(c, &p->row[k]);
    ad_ck_vec3(c, &p->gravity);
    ad_ck_f64(c, &p->h_prev);
    ad_ck_f64(c, &p->h_kick);
    ad_ck_int(c, &p->stepped);
    size_t n_shape = (size_t)cp->n_shape;
    ad_ck_count(c, &n_shape, SHAPE_BYTES, AD_MAX_SHAPES, "probe shape count");
    cp->n_shape = (int)n_shape;
    for (int k = 0; k < cp->n_shape; k++)
        io_shape(c, &cp->shape[k]);
    ad_ck_int(c, &cp->held);
    ad_ck_int(c, &cp->has_parts);
    io_parts(c, &cp->parts);
}

ad_status ad_probe_ck_write(ad_ck *c, const ad_probe *probe)
{
    ad_probe *p = (ad_probe *)probe; /* the writer only reads through the field pointers */
    ad_probe_couple *cp = p->ext;
    ad_ck_begin(c, AD_CK_PROBE, AD_CK_REQUIRED, "probe");
    size_t nb = (size_t)p->n_bodies, nj = (size_t)p->n_joints, nr = (size_t)p->n_rows;
    ad_ck_count(c, &nb, BODY_BYTES, AD_MAX_BODIES, "body count");
    ad_ck_count(c, &nj, JOINT_BYTES, AD_MAX_JOINTS, "joint count");
    ad_ck_count(c, &nr, ROW_BYTES, AD_MAX_ROWS, "constraint row count");
    io_probe(c, p, cp);
    ad_ck_end(c);
    return c->status;
}

static int finite3(ad_vec3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }
static int finite4(ad_quat q) { return isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z); }
static int positive(double v) { return v > 0 && isfinite(v); }

static void check_bodies(ad_ck *c, const ad_probe *p)
{
    for (int k = 0; k < p->n_bodies && ad_ck_ok(c); k++) {
        const ad_rbody *b = &p->body[k];
        int ok = positive(b->mass) && positive(b->inv_mass);
        for (int a = 0; a < 3; a++)
            ok = ok && positive(b->inertia_p[a]) && finite3(b->axis_p[a]);
        ad_ck_expect(c, ok, "body %d: mass or inertia not finite and > 0", k);
        ad_ck_expect(c, finite3(b->x) && finite4(b->q) && fabs(quat_norm(b->q) - 1.0) <= 1e-6 && finite3(b->v) &&
                            finite3(b->L) && finite3(b->force) && finite3(b->torque) &&
                            finite3(b->contact_force) && finite3(b->contact_torque),
                     "body %d: state or loads not finite", k);
    }
}

static void check_joints(ad_ck *c, const ad_probe *p)
{
    int next_row = 0;
    for (int k = 0; k < p->n_joints && ad_ck_ok(c); k++) {
        const ad_rjoint *j = &p->joint[k];
        const ad_joint_def *d = &j->def;
        ad_ck_expect(c, d->type >= AD_JOINT_SPHERICAL && d->type <= AD_JOINT_PLANAR, "joint %d: type %d", k,
                     (int)d->type);
        ad_ck_expect(c, d->body_a >= 0 && d->body_a < p->n_bodies && d->body_b >= -1 &&
                            d->body_b < p->n_bodies && d->body_a != d->body_b &&
                            (d->type != AD_JOINT_PLANAR || d->body_b == -1),
                     "joint %d: bodies %d and %d of %d", k, d->body_a, d->body_b, p->n_bodies);
        if (!ad_ck_ok(c))
            return;
        ad_ck_expect(c, j->first_row == next_row && j->n_rows == ad_joint_row_count(d) &&
                            j->n_rows <= p->n_rows - next_row,
                     "joint %d: rows %d..%lld do not follow the joints before it", k, j->first_row,
                     (long long)j->first_row + j->n_rows - 1);
        next_row += j->n_rows;
        const double v[6] = {d->stiffness_N_m, d->damping_N_s_m, d->rot_stiffness_Nm_rad, d->rot_damping_Nm_s_rad,
                             d->axial_stiffness_N_m, d->axial_damping_N_s_m};
        int ok = finite3(d->anchor_m) && finite3(d->axis) && finite3(j->ra_local) && finite3(j->rb_local) &&
                 finite3(j->axis_b) && finite3(j->t1_b) && finite3(j->t2_b) && finite3(j->axis_a) &&
                 finite4(j->q_rel0) && finite3(j->react_f) && finite3(j->react_t);
        for (int q = 0; q < 6; q++)
            ok = ok && v[q] >= 0 && isfinite(v[q]);
        ad_ck_expect(c, ok, "joint %d: a frame, reaction or stiffness not finite", k);
    }
    ad_ck_expect(c, next_row == p->n_rows, "the joints have %d rows, the probe %d", next_row, p->n_rows);
    for (int k = 0; k < p->n_rows && ad_ck_ok(c); k++) {
        const ad_row *r = &p->row[k];
        const ad_joint_def *d = r->joint >= 0 && r->joint < p->n_joints ? &p->joint[r->joint].def : NULL;
        ad_ck_expect(c, d && r->ba == d->body_a && r->bb == d->body_b && k >= p->joint[r->joint].first_row &&
                            k < p->joint[r->joint].first_row + p->joint[r->joint].n_rows,
                     "row %d: joint %d or bodies %d, %d inconsistent", k, r->joint, r->ba, r->bb);
        int ok = isfinite(r->err) && isfinite(r->gamma) && isfinite(r->bias) && isfinite(r->rhs) &&
                 isfinite(r->lambda) && r->k >= 0 && isfinite(r->k) && r->c >= 0 && isfinite(r->c);
        for (int q = 0; q < 6; q++)
            ok = ok && isfinite(r->ja[q]) && isfinite(r->jb[q]) && isfinite(r->wa[q]) && isfinite(r->wb[q]);
        ad_ck_expect(c, ok, "row %d: a coefficient is not finite", k);
    }
}

static void check_couple(ad_ck *c, const ad_probe *p, const ad_probe_couple *cp, const ad_bed *bed)
{
    for (int k = 0; k < cp->n_shape && ad_ck_ok(c); k++) {
        const ad_probe_shape *s = &cp->shape[k];
        ad_ck_expect(c, s->body >= 0 && s->body < p->n_bodies, "shape %d: body %d of %d", k, s->body,
                     p->n_bodies);
        ad_ck_expect(c, s->def.type >= AD_SHAPE_ROD && s->def.type <= AD_SHAPE_MESH, "shape %d: type %d", k,
                     (int)s->def.type);
        ad_ck_expect(c, finite3(s->offset) && finite4(s->orientation), "shape %d: placement not finite", k);
        ad_ck_expect(c, ad_bed_shape_pose(bed, s->wall, NULL, NULL) == AD_OK,
                     "shape %d: wall %d of the bed is not a shape", k, s->wall);
        ad_ck_expect(c, s->def.type != AD_SHAPE_MESH || ad_bed_wall_mesh(bed, s->wall),
                     "shape %d: a mesh shape on wall %d, which has no mesh", k, s->wall);
    }
    ad_ck_expect(c, cp->held == 0 || cp->held == 1, "held flag %d", cp->held);
    ad_ck_expect(c, cp->has_parts == 0 || cp->has_parts == 1, "parts flag %d", cp->has_parts);
    if (!cp->has_parts || !ad_ck_ok(c))
        return;
    const ad_probe_parts *pt = &cp->parts;
    int ok = pt->legs >= 2 && pt->legs <= AD_MAX_LEGS && pt->body >= 0 && pt->body < p->n_bodies &&
             pt->body_shape >= 0 && pt->body_shape < cp->n_shape;
    for (int k = 0; ok && k < pt->legs; k++)
        ok = pt->footpad_body[k] >= 0 && pt->footpad_body[k] < p->n_bodies && pt->anchor_body[k] >= 0 &&
             pt->anchor_body[k] < p->n_bodies && pt->footpad_shape[k] >= 0 && pt->footpad_shape[k] < cp->n_shape &&
             pt->anchor_shape[k] >= 0 && pt->anchor_shape[k] < cp->n_shape && pt->footpad_joint[k] >= 0 &&
             pt->footpad_joint[k] < p->n_joints && pt->anchor_joint[k] >= 0 && pt->anchor_joint[k] < p->n_joints;
    ad_ck_expect(c, ok, "the builder's parts refer to bodies, shapes or joints out of range");
}

ad_status ad_probe_ck_read(ad_ck *c, ad_bed *bed, ad_probe **out)
{
    *out = NULL;
    if (!ad_ck_enter(c, AD_CK_PROBE, 1, "probe"))
        return c->status;
    ad_probe *p = NULL;
    if (ad_probe_create(&p) != AD_OK)
        return ad_ck_fail(c, AD_ERR_NOMEM, "no memory for the probe");
    ad_probe_couple *cp = ad_probe_couple_get(p);
    if (!cp) {
        ad_probe_destroy(p);
        return ad_ck_fail(c, AD_ERR_NOMEM, "no memory for the probe");
    }
    size_t nb = 0, nj = 0, nr = 0;
    ad_ck_count(c, &nb, BODY_BYTES, AD_MAX_BODIES, "body count");
    ad_ck_count(c, &nj, JOINT_BYTES, AD_MAX_JOINTS, "joint count");
    ad_ck_count(c, &nr, ROW_BYTES, AD_MAX_ROWS, "constraint row count");
    p->n_bodies = (int)nb;
    p->n_joints = (int)nj;
    p->n_rows = (int)nr;
    io_probe(c, p, cp);
    check_bodies(c, p);
    check_joints(c, p);
    ad_ck_expect(c, finite3(p->gravity) && isfinite(p->h_prev) && p->h_prev >= 0 && isfinite(p->h_kick) &&
                        p->h_kick >= 0 && (p->stepped == 0 || p->stepped == 1),
                 "gravity or step lengths not finite");
    check_couple(c, p, cp, bed);
    for (int k = 0; k < cp->n_shape && ad_ck_ok(c); k++) /* a mesh shape's def points at the bed's copy */
        cp->shape[k].def.mesh = cp->shape[k].def.type == AD_SHAPE_MESH ? ad_bed_wall_mesh(bed, cp->shape[k].wall)
                                                                      : NULL;
    ad_ck_leave(c);
    if (ad_ck_ok(c) && ad_probe_reattach(p, bed) != AD_OK)
        ad_ck_fail(c, AD_ERR_NOMEM, "%s", ad_probe_errmsg(p));
    if (!ad_ck_ok(c)) {
        ad_probe_destroy(p);
        return c->status;
    }
    *out = p;
    return AD_OK;
}
