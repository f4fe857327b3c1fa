/* Walls: the public wall calls and the contact geometry of each wall type
 * (physics.md §6: closest point, n from the wall to the particle, δ = R − s). */
#include <math.h>
#include <string.h>

#include "bed/bed_internal.h"
#include "common/vec3.h"

static ad_vec3 any_perpendicular(ad_vec3 u)
{
    ad_vec3 a = fabs(u.x) < 0.9 ? v3(1, 0, 0) : v3(0, 1, 0);
    return v3_unit(v3_cross(u, a));
}

/* Thin two-sided surface of revolution: meridional segment (z0, r0)–(z1, r1) about the axis
 * through point with unit axis u. */
static int revolved_contact(const ad_wall *w, double z0, double r0, double z1, double r1,
                            ad_vec3 x, double r, ad_wall_hit *hit)
{
    ad_vec3 u = w->axis;
    ad_vec3 d = v3_sub(x, w->point);
    double z = v3_dot(d, u);
    ad_vec3 perp = v3_sub(d, v3_scale(u, z));
    double rho = v3_norm(perp);
    ad_vec3 e = rho > 1e-14 * r ? v3_scale(perp, 1.0 / rho) : any_perpendicular(u);
    double dz = z1 - z0, dr = r1 - r0;
    double len2 = dz * dz + dr * dr;
    double t = len2 > 0 ? ((z - z0) * dz + (rho - r0) * dr) / len2 : 0.0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    double qz = z0 + t * dz, qr = r0 + t * dr;
    double sz = z - qz, sr = rho - qr;
    double s = sqrt(sz * sz + sr * sr);
    if (s >= r)
        return 0;
    double nz, nr;
    if (s > 1e-12 * r) {
        nz = sz / s;
        nr = sr / s;
    } else { /* centre on the surface: use the segment's normal */
        double l = sqrt(len2);
        nz = -dr / l;
        nr = dz / l;
    }
    hit->feature = 0;
    hit->curvature_radius = 0.0;
    hit->n = v3_add(v3_scale(u, nz), v3_scale(e, nr));
    hit->overlap = r - s;
    hit->point = v3_add(w->point, v3_add(v3_scale(u, qz), v3_scale(e, qr)));
    return 1;
}

int ad_wall_contacts(const ad_wall *w, ad_vec3 x, double r, ad_wall_hit hits[6])
{
    switch (w->def.type) {
    case AD_WALL_PLANE: {
        double s = v3_dot(v3_sub(x, w->point), w->axis);
        if (s >= r || s <= -r)
            return 0;
        hits[0].feature = 0;
        hits[0].curvature_radius = 0.0;
        hits[0].n = w->axis;
        hits[0].overlap = r - s;
        hits[0].point = v3_sub(x, v3_scale(w->axis, s));
        return 1;
    }
    case AD_WALL_BOX: {
        int m = 0;
        const double xs[3] = {x.x, x.y, x.z};
        const double lo[3] = {w->lo.x, w->lo.y, w->lo.z}, hi[3] = {w->hi.x, w->hi.y, w->hi.z};
        for (int f = 0; f < 6; f++) {
            if (!(w->def.faces_mask & (1u << f)))
                continue;
            int a = f / 2;
            double s = (f & 1) ? hi[a] - xs[a] : xs[a] - lo[a];
            if (s >= r || s <= -r)
                continue;
            double nv[3] = {0, 0, 0};
            nv[a] = (f & 1) ? -1.0 : 1.0;
            double pv[3] = {xs[0], xs[1], xs[2]};
            pv[a] = (f & 1) ? hi[a] : lo[a];
            hits[m].feature = f;
            hits[m].curvature_radius = 0.0;
            hits[m].n = v3(nv[0], nv[1], nv[2]);
            hits[m].overlap = r - s;
            hits[m].point = v3(pv[0], pv[1], pv[2]);
            m++;
        }
        return m;
    }
    case AD_WALL_CYLINDER:
        return revolved_contact(w, 0, w->def.radius_m, w->def.height_m, w->def.radius_m, x, r, hits);
    case AD_WALL_CONE:
        return revolved_contact(w, 0, w->def.radius_m, w->def.height_m, w->def.radius2_m, x, r, hits);
    case AD_WALL_DISK:
        return revolved_contact(w, 0, 0, 0, w->def.radius_m, x, r, hits);
    case AD_WALL_SHAPE:
        return ad_shape_contacts(w, x, r, hits);
    }
    return 0;
}

ad_vec3 ad_wall_point_velocity(const ad_wall *w, ad_vec3 c)
{
    if (w->def.type == AD_WALL_SHAPE) /* v + ω × (c − origin) */
        return v3_add(w->shape.velocity, v3_cross(w->shape.omega, v3_sub(c, w->point)));
    ad_vec3 v = w->def.velocity_m_s;
    if (w->def.spin_rad_s != 0.0)
        v = v3_add(v, v3_cross(v3_scale(w->axis, w->def.spin_rad_s), v3_sub(c, w->point)));
    return v;
}

/* ---- public calls ---- */
static ad_status check_wall(ad_bed *b, const ad_wall_def *d)
{
    if (d->material < 0 || d->material >= b->n_mat)
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: material = %d; must be in 0..%d",
                       d->material, b->n_mat - 1);
    if (!v3_isfinite(d->point_m) || !v3_isfinite(d->velocity_m_s) || !isfinite(d->spin_rad_s))
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: point, velocity or spin not finite");
    switch (d->type) {
    case AD_WALL_PLANE:
    case AD_WALL_CYLINDER:
    case AD_WALL_CONE:
    case AD_WALL_DISK:
        if (!v3_isfinite(d->normal) || v3_norm(d->normal) < 1e-12)
            return ad_fail(&b->err, AD_ERR_INVALID, "wall: normal/axis has zero length");
        break;
    case AD_WALL_BOX:
        if (!(d->hi_m.x > d->lo_m.x && d->hi_m.y > d->lo_m.y && d->hi_m.z > d->lo_m.z))
            return ad_fail(&b->err, AD_ERR_INVALID, "wall: box hi_m must exceed lo_m on every axis");
        if (d->faces_mask == 0 || d->faces_mask > 0x3f)
            return ad_fail(&b->err, AD_ERR_INVALID, "wall: faces_mask = 0x%x; must be in 0x1..0x3f",
                           d->faces_mask);
        break;
    case AD_WALL_SHAPE:
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: type AD_WALL_SHAPE; add shapes with ad_bed_add_shape");
    default:
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: type = %d; must be 1..5", (int)d->type);
    }
    if ((d->type == AD_WALL_CYLINDER || d->type == AD_WALL_DISK || d->type == AD_WALL_CONE) &&
        !(d->radius_m >= 0 && isfinite(d->radius_m)))
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: radius_m = %g m; must be >= 0", d->radius_m);
    if ((d->type == AD_WALL_CYLINDER || d->type == AD_WALL_DISK) && !(d->radius_m > 0))
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: radius_m = %g m; must be > 0", d->radius_m);
    if (d->type == AD_WALL_CONE && !(d->radius2_m >= 0 && isfinite(d->radius2_m)))
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: radius2_m = %g m; must be >= 0", d->radius2_m);
    if ((d->type == AD_WALL_CYLINDER || d->type == AD_WALL_CONE) &&
        !(d->height_m > 0 && isfinite(d->height_m)))
        return ad_fail(&b->err, AD_ERR_INVALID, "wall: height_m = %g m; must be > 0", d->height_m);
    return AD_OK;
}

ad_status ad_bed_add_wall(ad_bed *b, const ad_wall_def *d, int *id)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_add_wall: bed is NULL");
    if (!d)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_add_wall: def is NULL");
    AD_TRY(check_wall(b, d));
    if (b->n_wall >= AD_MAX_WALLS)
        return ad_fail(&b->err, AD_ERR_CAPACITY, "bed: %d walls already; at most %d", b->n_wall,
                       AD_MAX_WALLS);
    ad_wall *w = &b->wall[b->n_wall];
    memset(w, 0, sizeof *w);
    w->def = *d;
    w->point = d->point_m;
    w->axis = v3_unit(d->normal);
    w->lo = d->lo_m;
    w->hi = d->hi_m;
    w->enabled = 1;
    if (id)
        *id = b->n_wall;
    b->n_wall++;
    b->forces_valid = 0;
    return AD_OK;
}

static ad_status wall_index_ok(const ad_bed *b, int wall)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "wall call: bed is NULL");
    if (wall < 0 || wall >= b->n_wall)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_INVALID, "wall = %d; must be in 0..%d", wall,
                       b->n_wall - 1);
    return AD_OK;
}

ad_status ad_bed_wall_set_velocity(ad_bed *b, int wall, ad_vec3 v)
{
    AD_TRY(wall_index_ok(b, wall));
    if (!v3_isfinite(v))
        return ad_fail(&b->err, AD_ERR_INVALID, "wall %d: velocity not finite", wall);
    if (b->wall[wall].def.type == AD_WALL_SHAPE)
        return ad_fail(&b->err, AD_ERR_INVALID,
                       "wall %d is a shape: it moves only through ad_bed_shape_set_pose", wall);
    b->wall[wall].def.velocity_m_s = v;
    return AD_OK;
}

ad_status ad_bed_wall_set_enabled(ad_bed *b, int wall, int enabled)
{
    AD_TRY(wall_index_ok(b, wall));
    b->wall[wall].enabled = enabled != 0;
    b->forces_valid = 0;
    return AD_OK;
}

ad_status ad_bed_wall_position(const ad_bed *b, int wall, ad_vec3 *p)
{
    AD_TRY(wall_index_ok(b, wall));
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_wall_position: out is NULL");
    const ad_wall *w = &b->wall[wall];
    *p = w->def.type == AD_WALL_BOX ? v3_scale(v3_add(w->lo, w->hi), 0.5) : w->point;
    return AD_OK;
}

ad_status ad_bed_wall_load(const ad_bed *b, int wall, ad_vec3 *force, ad_vec3 *torque)
{
    AD_TRY(wall_index_ok(b, wall));
    if (force)
        *force = b->wall[wall].force;
    if (torque)
        *torque = b->wall[wall].torque;
    return AD_OK;
}
