/* The probe's shapes and its coupling to a bed: shapes become shape walls of the bed, and the
 * probe advances inside the bed's step loop through the step hook (DESIGN.md, "The probe").
 *
 * Order within one bed step n → n+1 (both leapfrog schemes share the clock):
 *   hook: read the shapes' loads of the last force evaluation (at t_n), sum them per body as
 *         force and torque about the body's centre of mass, call the scenario's load
 *         function, advance the bodies (joints solved with CHOLMOD) to t_{n+1}, and set the
 *         shapes' poses and velocities for the step's force evaluation. */
#include <stdlib.h>
#include <string.h>

#include "common/error.h"
#include "common/vec3.h"
#include "probe/couple.h"
#include "probe/probe_internal.h"
#include "common/quat.h"

static void couple_free(void *ext) { free(ext); }

static int couple_clone(const void *src, void **dst)
{
    ad_probe_couple *c = malloc(sizeof *c);
    if (!c)
        return 1;
    memcpy(c, src, sizeof *c);
    /* a clone is not attached to any bed (ad_probe_clone_attached rebinds it to a copy of
     * the bed, whose walls have the same indices) */
    c->bed = NULL;
    *dst = c;
    return 0;
}

ad_probe_couple *ad_probe_couple_get(ad_probe *p)
{
    if (!p->ext) {
        ad_probe_couple *c = calloc(1, sizeof *c);
        if (!c)
            return NULL;
        p->ext = c;
        p->ext_free = couple_free;
        p->ext_clone = couple_clone;
    }
    return p->ext;
}

const ad_probe_couple *ad_probe_couple_peek(const ad_probe *p) { return p->ext; }

static int shape_check(ad_probe *p, const ad_shape_def *d)
{
    if (d->type < AD_SHAPE_ROD || d->type > AD_SHAPE_MESH)
        return ad_fail(ad_probe_err(p), AD_ERR_INVALID, "probe shape: type = %d; must be 1..5",
                       (int)d->type);
    if (d->type == AD_SHAPE_MESH && !d->mesh)
        return ad_fail(ad_probe_err(p), AD_ERR_NULL, "probe shape: mesh shape without a mesh");
    return AD_OK;
}

ad_status ad_probe_add_shape(ad_probe *p, int body, const ad_shape_def *d, ad_vec3 offset,
                             ad_quat q, int *shape)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_add_shape: probe is NULL");
    if (!d)
        return ad_fail(ad_probe_err(p), AD_ERR_NULL, "ad_probe_add_shape: def is NULL");
    if (body < 0 || body >= ad_probe_body_count(p))
        return ad_fail(ad_probe_err(p), AD_ERR_INVALID, "probe shape: body = %d; must be in 0..%d",
                       body, ad_probe_body_count(p) - 1);
    if (!v3_isfinite(offset) || !(fabs(quat_norm(q) - 1.0) <= 1e-6))
        return ad_fail(ad_probe_err(p), AD_ERR_INVALID,
                       "probe shape: offset not finite or orientation not a unit quaternion");
    AD_TRY(shape_check(p, d));
    ad_probe_couple *c = ad_probe_couple_get(p);
    if (!c)
        return ad_fail(ad_probe_err(p), AD_ERR_NOMEM, "probe: no memory for shapes");
    if (c->bed)
        return ad_fail(ad_probe_err(p), AD_ERR_STATE, "probe: already attached; add shapes before");
    if (c->n_shape >= AD_MAX_SHAPES)
        return ad_fail(ad_probe_err(p), AD_ERR_CAPACITY, "probe: %d shapes already; at most %d",
                       c->n_shape, AD_MAX_SHAPES);
    ad_probe_shape *s = &c->shape[c->n_shape];
    s->body = body;
    s->def = *d;
    s->offset = offset;
    s->orientation = quat_normalize(q);
    s->wall = -1;
    if (shape)
        *shape = c->n_shape;
    c->n_shape++;
    return AD_OK;
}

int ad_probe_shape_count(const ad_probe *p)
{
    const ad_probe_couple *c = p ? ad_probe_couple_peek(p) : NULL;
    return c ? c->n_shape : 0;
}

/* World pose and velocity of shape s from its body's state. */
static void shape_pose(const ad_probe *p, const ad_probe_shape *s, ad_vec3 *pos, ad_quat *q,
                       ad_vec3 *vel, ad_vec3 *omega)
{
    ad_vec3 com, v, w;
    ad_quat qb;
    ad_probe_body_pose(p, s->body, &com, &qb);
    ad_probe_body_velocity(p, s->body, &v, &w);
    const ad_vec3 arm = quat_rotate(qb, s->offset);
    *pos = v3_add(com, arm);
    *q = quat_mul(qb, s->orientation);
    *vel = v3_add(v, v3_cross(w, arm));
    *omega = w;
}

static ad_status place_shapes(ad_probe *p, ad_probe_couple *c)
{
    for (int k = 0; k < c->n_shape; k++) {
        ad_vec3 pos, vel, om;
        ad_quat q;
        shape_pose(p, &c->shape[k], &pos, &q, &vel, &om);
        ad_status st = ad_bed_shape_set_pose(c->bed, c->shape[k].wall, pos, q, vel, om);
        if (st != AD_OK)
            return ad_fail(ad_probe_err(p), st, "probe: shape %d: %s", k, ad_bed_errmsg(c->bed));
    }
    return AD_OK;
}

/* Load on shape k: force and torque about its body's centre of mass, from the bed. */
static void shape_load(const ad_probe *p, const ad_probe_couple *c, int k, ad_vec3 *f, ad_vec3 *t)
{
    const ad_probe_shape *s = &c->shape[k];
    ad_vec3 F, T, origin, com;
    ad_quat q, qb;
    ad_bed_wall_load(c->bed, s->wall, &F, &T);
    ad_bed_shape_pose(c->bed, s->wall, &origin, &q);
    ad_probe_body_pose(p, s->body, &com, &qb);
    *f = F;
    /* T about the shape's origin → about the centre of mass: T + (origin − com) × F */
    *t = v3_add(T, v3_cross(v3_sub(origin, com), F));
}

static ad_status hook(ad_bed *bed, void *user)
{
    ad_probe *p = user;
    ad_probe_couple *c = p->ext;
    if (c->held)
        return AD_OK; /* shapes stay where they are, at rest */
    const int nb = ad_probe_body_count(p);
    ad_vec3 f[AD_MAX_BODIES], t[AD_MAX_BODIES];
    for (int b = 0; b < nb; b++)
        f[b] = t[b] = v3(0, 0, 0);
    for (int k = 0; k < c->n_shape; k++) {
        ad_vec3 fk, tk;
        shape_load(p, c, k, &fk, &tk);
        const int b = c->shape[k].body;
        f[b] = v3_add(f[b], fk);
        t[b] = v3_add(t[b], tk);
    }
    for (int b = 0; b < nb; b++)
        ad_probe_set_contact_load(p, b, f[b], t[b]);
    if (c->load_fn)
        AD_TRY(c->load_fn(p, ad_bed_time(bed), c->load_user));
    AD_TRY(ad_probe_advance(p, ad_bed_time_step(bed)));
    return place_shapes(p, c);
}

ad_status ad_probe_attach(ad_probe *p, ad_bed *bed)
{
    if (!p || !bed)
        return ad_fail(p ? ad_probe_err(p) : NULL, AD_ERR_NULL, "ad_probe_attach: NULL argument");
    ad_probe_couple *c = ad_probe_couple_get(p);
    if (!c)
        return ad_fail(ad_probe_err(p), AD_ERR_NOMEM, "probe: no memory for shapes");
    if (c->bed)
        return ad_fail(ad_probe_err(p), AD_ERR_STATE, "probe: already attached to a bed");
    for (int k = 0; k < c->n_shape; k++) {
        ad_vec3 pos, vel, om;
        ad_quat q;
        shape_pose(p, &c->shape[k], &pos, &q, &vel, &om);
        ad_status st = ad_bed_add_shape(bed, &c->shape[k].def, pos, q, &c->shape[k].wall);
        if (st != AD_OK)
            return ad_fail(ad_probe_err(p), st, "probe: shape %d: %s", k, ad_bed_errmsg(bed));
    }
    c->bed = bed;
    AD_TRY(place_shapes(p, c));
    AD_TRY(ad_bed_set_step_hook(bed, hook, p));
    p->attached = 1;
    return AD_OK;
}

ad_status ad_probe_reattach(ad_probe *p, ad_bed *bed)
{
    ad_probe_couple *c = ad_probe_couple_get(p);
    if (!c)
        return ad_fail(ad_probe_err(p), AD_ERR_NOMEM, "probe: no memory");
    c->bed = bed;
    AD_TRY(ad_bed_set_step_hook(bed, hook, p));
    p->attached = 1;
    return AD_OK;
}

ad_bed *ad_probe_bed(const ad_probe *p)
{
    const ad_probe_couple *c = p ? ad_probe_couple_peek(p) : NULL;
    return c ? c->bed : NULL;
}

ad_status ad_probe_set_load_fn(ad_probe *p, ad_probe_load_fn fn, void *user)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_set_load_fn: probe is NULL");
    ad_probe_couple *c = ad_probe_couple_get(p);
    if (!c)
        return ad_fail(ad_probe_err(p), AD_ERR_NOMEM, "probe: no memory");
    c->load_fn = fn;
    c->load_user = user;
    return AD_OK;
}

ad_status ad_probe_shape_load(const ad_probe *p, int shape, ad_vec3 *force, ad_vec3 *torque)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_shape_load: probe is NULL");
    const ad_probe_couple *c = ad_probe_couple_peek(p);
    if (!c || shape < 0 || shape >= c->n_shape)
        return ad_fail(ad_probe_err((ad_probe *)p), AD_ERR_INVALID,
                       "probe: shape = %d; must be in 0..%d", shape, (c ? c->n_shape : 0) - 1);
    if (!c->bed)
        return ad_fail(ad_probe_err((ad_probe *)p), AD_ERR_STATE, "probe: not attached to a bed");
    ad_vec3 f, t;
    shape_load(p, c, shape, &f, &t);
    if (force)
        *force = f;
    if (torque)
        *torque = t;
    return AD_OK;
}

ad_status ad_probe_clone_attached(const ad_probe *p, ad_bed **bed_out, ad_probe **probe_out)
{
    if (!p || !bed_out || !probe_out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_clone_attached: NULL argument");
    *bed_out = NULL;
    *probe_out = NULL;
    const ad_probe_couple *c = ad_probe_couple_peek(p);
    if (!c || !c->bed)
        return ad_fail(ad_probe_err((ad_probe *)p), AD_ERR_STATE, "probe: not attached to a bed");
    ad_bed *nb;
    ad_probe *np;
    AD_TRY(ad_bed_clone(c->bed, &nb));
    ad_status st = ad_probe_clone(p, &np);
    if (st != AD_OK) {
        ad_bed_destroy(nb);
        return st;
    }
    ad_probe_couple *nc = np->ext;
    nc->bed = nb;
    np->attached = 1;
    if ((st = ad_bed_set_step_hook(nb, hook, np)) != AD_OK) {
        ad_probe_destroy(np);
        ad_bed_destroy(nb);
        return st;
    }
    *bed_out = nb;
    *probe_out = np;
    return AD_OK;
}

ad_status ad_probe_set_held(ad_probe *p, int held)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_set_held: probe is NULL");
    ad_probe_couple *c = ad_probe_couple_get(p);
    if (!c)
        return ad_fail(ad_probe_err(p), AD_ERR_NOMEM, "probe: no memory");
    c->held = held != 0;
    if (c->held) {
        /* at rest: zero velocities, and the shapes told so */
        for (int b = 0; b < p->n_bodies; b++) {
            p->body[b].v = v3(0, 0, 0);
            p->body[b].L = v3(0, 0, 0);
        }
        if (c->bed)
            AD_TRY(place_shapes(p, c));
    }
    return AD_OK;
}

ad_status ad_probe_move(ad_probe *p, ad_vec3 d)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_move: probe is NULL");
    if (!v3_isfinite(d))
        return ad_fail(ad_probe_err(p), AD_ERR_INVALID, "probe move: displacement not finite");
    for (int j = 0; j < p->n_joints; j++)
        if (p->joint[j].def.body_b < 0)
            return ad_fail(ad_probe_err(p), AD_ERR_STATE,
                           "probe move: joint %d holds a body to the ground; cannot move the probe", j);
    for (int b = 0; b < p->n_bodies; b++)
        p->body[b].x = v3_add(p->body[b].x, d);
    ad_probe_couple *c = p->ext;
    if (c && c->bed)
        AD_TRY(place_shapes(p, c));
    return AD_OK;
}
