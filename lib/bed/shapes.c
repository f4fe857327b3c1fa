/* Rigid shapes (AD_WALL_SHAPE walls): validation, pose, the step hook, and the contact
 * geometry in the shape's local frame (physics.md §6: closest point c on the solid's
 * surface, n from the solid to the particle, δ = R − |x − c|; a centre inside the solid is
 * pushed out through the nearest surface point with δ = R + depth).
 *
 * Rods, disks and caps are solids of revolution about local z: their meridional profile
 * (ρ, z) is a short list of segments and circular arcs, and the closest point is the nearest
 * of the pieces. Boxes clamp to the half extents. Meshes are searched triangle by triangle
 * (closest point on a triangle: Ericson, Real-Time Collision Detection, §5.1.5), see
 * mesh_contacts for how contacts sharing a particle are reduced. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bed/bed_internal.h"
#include "bed/mesh.h"
#include "common/quat.h"
#include "common/vec3.h"

ad_shape_def ad_shape_def_default(void)
{
    ad_shape_def d;
    memset(&d, 0, sizeof d);
    d.type = AD_SHAPE_ROD;
    d.tip = AD_TIP_FLAT;
    return d;
}

/* ---- rotations ---- */
static ad_vec3 rot_apply(const double m[9], ad_vec3 v) /* local → world */
{
    return v3(m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
              m[6] * v.x + m[7] * v.y + m[8] * v.z);
}

static ad_vec3 rot_apply_t(const double m[9], ad_vec3 v) /* world → local */
{
    return v3(m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
              m[2] * v.x + m[5] * v.y + m[8] * v.z);
}

/* Rotation angle of q_b q_a⁻¹ (rad, in [0, π]). */
static double quat_angle_between(ad_quat a, ad_quat b) { return quat_angle(quat_mul(b, quat_conj(a))); }

static ad_status check_quat(ad_errbuf *e, const char *who, ad_quat *q)
{
    const double n = sqrt(q->w * q->w + q->x * q->x + q->y * q->y + q->z * q->z);
    if (!isfinite(n) || fabs(n - 1.0) > 1e-6)
        return ad_fail(e, AD_ERR_INVALID, "%s: orientation quaternion norm = %g; must be 1 within 1e-6",
                       who, n);
    q->w /= n;
    q->x /= n;
    q->y /= n;
    q->z /= n;
    return AD_OK;
}

/* ---- the meridional profile ---- */
static ad_profile_piece seg(double r0, double z0, double r1, double z1, double nr, double nz)
{
    ad_profile_piece p = {0, r0, z0, r1, z1, nr, nz};
    return p;
}

static ad_profile_piece arc(double zc, double radius, double phi0, double phi1)
{
    ad_profile_piece p = {1, radius, zc, phi0, phi1, 0, 0};
    return p;
}

/* Pieces, local bounding box and bounding radius of a validated def. */
static void shape_setup(ad_shape *s)
{
    const ad_shape_def *d = &s->def;
    const double a = d->radius_m, L = d->length_m;
    s->n_piece = 0;
    switch (d->type) {
    case AD_SHAPE_ROD: {
        double zs = L; /* where the cylinder side ends */
        if (d->tip == AD_TIP_CONE)
            zs = L - d->tip_length_m;
        else if (d->tip == AD_TIP_HEMISPHERE)
            zs = L - a;
        s->piece[s->n_piece++] = seg(0, 0, a, 0, 0, -1); /* root end */
        s->piece[s->n_piece++] = seg(a, 0, a, zs, 1, 0); /* side */
        if (d->tip == AD_TIP_FLAT) {
            s->piece[s->n_piece++] = seg(a, L, 0, L, 0, 1);
        } else if (d->tip == AD_TIP_CONE) {
            const double tl = d->tip_length_m, l = sqrt(tl * tl + a * a);
            s->piece[s->n_piece++] = seg(a, zs, 0, L, tl / l, a / l);
        } else {
            s->piece[s->n_piece++] = arc(zs, a, 0.0, 0.5 * AD_PI);
        }
        s->lo = v3(-a, -a, 0);
        s->hi = v3(a, a, L);
        s->bound_radius = sqrt(a * a + L * L);
        break;
    }
    case AD_SHAPE_DISK:
        s->piece[s->n_piece++] = seg(0, -L, a, -L, 0, -1); /* contact face */
        s->piece[s->n_piece++] = seg(a, -L, a, 0, 1, 0);
        s->piece[s->n_piece++] = seg(a, 0, 0, 0, 0, 1);
        s->lo = v3(-a, -a, -L);
        s->hi = v3(a, a, 0);
        s->bound_radius = sqrt(a * a + L * L);
        break;
    case AD_SHAPE_CAP: {
        const double rs = d->sphere_radius_m, h = d->cap_height_m, zc = rs - h;
        const double rim = sqrt(h * (2.0 * rs - h));
        s->piece[s->n_piece++] = seg(rim, 0, 0, 0, 0, 1); /* flat face */
        s->piece[s->n_piece++] = arc(zc, rs, acos(-zc / rs), AD_PI);
        s->lo = v3(-rim, -rim, -h);
        s->hi = v3(rim, rim, 0);
        s->bound_radius = rim > h ? rim : h;
        break;
    }
    case AD_SHAPE_BOX:
        s->hi = d->half_extent_m;
        s->lo = v3_scale(d->half_extent_m, -1.0);
        s->bound_radius = v3_norm(d->half_extent_m);
        break;
    case AD_SHAPE_MESH:
        s->lo = s->mesh->lo;
        s->hi = s->mesh->hi;
        s->bound_radius = s->mesh->bound_radius;
        break;
    }
}

/* 1 if the meridional point (ρ, z) is inside the solid of revolution. */
static int profile_inside(const ad_shape *s, double rho, double z)
{
    const ad_shape_def *d = &s->def;
    const double a = d->radius_m, L = d->length_m;
    switch (d->type) {
    case AD_SHAPE_ROD:
        if (z < 0 || rho > a)
            return 0;
        if (d->tip == AD_TIP_FLAT)
            return z <= L;
        if (d->tip == AD_TIP_CONE) {
            const ad_profile_piece *p = &s->piece[2];
            return (rho - p->r0) * p->nr + (z - p->z0) * p->nz <= 0;
        }
        return z <= L - a || rho * rho + (z - (L - a)) * (z - (L - a)) <= a * a;
    case AD_SHAPE_DISK:
        return z >= -L && z <= 0 && rho <= a;
    case AD_SHAPE_CAP: {
        const double zc = d->sphere_radius_m - d->cap_height_m;
        return z <= 0 && rho * rho + (z - zc) * (z - zc) <= d->sphere_radius_m * d->sphere_radius_m;
    }
    default:
        return 0;
    }
}

/* Nearest point (qr, qz) of piece p to (ρ, z); returns the squared distance and the piece's
 * outward normal at the point (for a centre on the surface). */
static double piece_closest(const ad_profile_piece *p, double rho, double z, double *qr, double *qz,
                            double *nr, double *nz)
{
    if (!p->arc) {
        const double dr = p->r1 - p->r0, dz = p->z1 - p->z0, len2 = dr * dr + dz * dz;
        double t = len2 > 0 ? ((rho - p->r0) * dr + (z - p->z0) * dz) / len2 : 0.0;
        t = t < 0 ? 0 : (t > 1 ? 1 : t);
        *qr = p->r0 + t * dr;
        *qz = p->z0 + t * dz;
        *nr = p->nr;
        *nz = p->nz;
    } else {
        const double R = p->r0, zc = p->z0, dz = z - zc;
        const double phi = atan2(rho, dz), dist = sqrt(rho * rho + dz * dz);
        double ph;
        if (phi >= p->r1 && phi <= p->z1 && dist > 0)
            ph = phi;
        else /* nearest end in angle (distance grows with the angle on a circle) */
            ph = fabs(phi - p->r1) <= fabs(phi - p->z1) ? p->r1 : p->z1;
        if (ph == phi) {
            *nr = rho / dist;
            *nz = dz / dist;
        } else {
            *nr = sin(ph);
            *nz = cos(ph);
        }
        *qr = R * *nr;
        *qz = zc + R * *nz;
    }
    const double er = rho - *qr, ez = z - *qz;
    return er * er + ez * ez;
}

/* One contact of a convex solid from its local closest point: pl (particle centre, local),
 * ql (closest surface point, local), inside flag, fallback outward normal nl. */
static int convex_hit(const ad_wall *w, ad_vec3 pl, ad_vec3 ql, ad_vec3 nl_surface, int inside,
                      double curv, double r, ad_wall_hit *hit)
{
    const ad_vec3 d = v3_sub(pl, ql);
    const double s = v3_norm(d);
    const double overlap = inside ? r + s : r - s;
    if (!(overlap > 0))
        return 0;
    ad_vec3 nl;
    if (s > 1e-12 * r)
        nl = v3_scale(d, (inside ? -1.0 : 1.0) / s);
    else
        nl = nl_surface;
    const ad_shape *sh = &w->shape;
    hit->feature = 0;
    hit->n = rot_apply(sh->rot, nl);
    hit->overlap = overlap;
    hit->point = v3_add(w->point, rot_apply(sh->rot, ql));
    hit->curvature_radius = inside ? 0.0 : curv;
    return 1;
}

static int revolved_hit(const ad_wall *w, ad_vec3 pl, double r, ad_wall_hit *hit)
{
    const ad_shape *s = &w->shape;
    const double rho = sqrt(pl.x * pl.x + pl.y * pl.y), z = pl.z;
    const double ex = rho > 1e-14 * r ? pl.x / rho : 1.0, ey = rho > 1e-14 * r ? pl.y / rho : 0.0;
    double best = INFINITY, qr = 0, qz = 0, nr = 0, nz = 1;
    int kbest = 0;
    for (int k = 0; k < s->n_piece; k++) {
        double a, b, c, e;
        const double d2 = piece_closest(&s->piece[k], rho, z, &a, &b, &c, &e);
        if (d2 < best) {
            best = d2;
            qr = a;
            qz = b;
            nr = c;
            nz = e;
            kbest = k;
        }
    }
    const ad_profile_piece *p = &s->piece[kbest];
    /* spherical surfaces (hemisphere tip, cap) get the R* of two spheres, but not at the ends
     * of their arc (the rim edge of a cap, the joint with the rod side) */
    double curv = 0.0;
    if (p->arc) {
        const double phi = atan2(qr, qz - p->z0);
        if (phi > p->r1 + 1e-9 && phi < p->z1 - 1e-9)
            curv = p->r0;
        else if (p->r1 == 0.0 && phi < p->z1 - 1e-9)
            curv = p->r0; /* the pole of a hemisphere is on the arc, not an edge */
        else if (p->z1 == AD_PI && phi > p->r1 + 1e-9)
            curv = p->r0; /* the pole of a cap */
    }
    const int inside = profile_inside(s, rho, z);
    return convex_hit(w, pl, v3(qr * ex, qr * ey, qz), v3(nr * ex, nr * ey, nz), inside, curv, r, hit);
}

static int box_hit(const ad_wall *w, ad_vec3 pl, double r, ad_wall_hit *hit)
{
    const ad_vec3 h = w->shape.def.half_extent_m;
    const double p[3] = {pl.x, pl.y, pl.z}, he[3] = {h.x, h.y, h.z};
    double q[3];
    int outside = 0;
    for (int a = 0; a < 3; a++) {
        q[a] = p[a] < -he[a] ? -he[a] : (p[a] > he[a] ? he[a] : p[a]);
        outside |= q[a] != p[a];
    }
    double nl[3] = {0, 0, 0};
    if (!outside) { /* inside: the nearest face */
        int am = 0;
        double dm = INFINITY;
        for (int a = 0; a < 3; a++) {
            const double dep = he[a] - fabs(p[a]);
            if (dep < dm) {
                dm = dep;
                am = a;
            }
        }
        const double sg = p[am] < 0 ? -1.0 : 1.0;
        q[am] = sg * he[am];
        nl[am] = sg;
    } else {
        nl[2] = 1.0; /* used only for a centre exactly on the surface */
        for (int a = 0; a < 3; a++)
            if (p[a] != q[a]) {
                nl[2] = 0.0;
                nl[a] = p[a] > q[a] ? 1.0 : -1.0;
                break;
            }
    }
    return convex_hit(w, pl, v3(q[0], q[1], q[2]), v3(nl[0], nl[1], nl[2]), !outside, 0.0, r, hit);
}

/* Closest point on triangle a, b, c to p (Ericson 2005, §5.1.5); *face = 1 if it lies
 * inside the triangle (not on an edge or a vertex). */
static ad_vec3 closest_on_triangle(ad_vec3 p, ad_vec3 a, ad_vec3 b, ad_vec3 c, int *face)
{
    const ad_vec3 ab = v3_sub(b, a), ac = v3_sub(c, a), ap = v3_sub(p, a);
    *face = 0;
    const double d1 = v3_dot(ab, ap), d2 = v3_dot(ac, ap);
    if (d1 <= 0 && d2 <= 0)
        return a;
    const ad_vec3 bp = v3_sub(p, b);
    const double d3 = v3_dot(ab, bp), d4 = v3_dot(ac, bp);
    if (d3 >= 0 && d4 <= d3)
        return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0)
        return v3_add(a, v3_scale(ab, d1 / (d1 - d3)));
    const ad_vec3 cp = v3_sub(p, c);
    const double d5 = v3_dot(ab, cp), d6 = v3_dot(ac, cp);
    if (d6 >= 0 && d5 <= d6)
        return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0)
        return v3_add(a, v3_scale(ac, d2 / (d2 - d6)));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return v3_add(b, v3_scale(v3_sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    const double den = 1.0 / (va + vb + vc);
    *face = 1;
    return v3_add(a, v3_add(v3_scale(ab, vb * den), v3_scale(ac, vc * den)));
}

typedef struct mesh_cand {
    ad_vec3 q, n; /* local frame */
    double overlap;
    uint32_t tri;
} mesh_cand;

/* Candidate contact of triangle t with the particle (pl, r), local frame; 0 if none. A
 * centre behind a face (inside the solid) is pushed out along the face normal. */
static int mesh_candidate(const ad_mesh *m, uint32_t t, ad_vec3 pl, double r, mesh_cand *c)
{
    const double *sp = m->sphere + 4 * (size_t)t;
    const double dx = pl.x - sp[0], dy = pl.y - sp[1], dz = pl.z - sp[2], lim = r + sp[3];
    if (dx * dx + dy * dy + dz * dz >= lim * lim)
        return 0;
    const uint32_t *v = m->tri + 3 * (size_t)t;
    const double *va = m->vertex + 3 * (size_t)v[0], *vb = m->vertex + 3 * (size_t)v[1],
                 *vc = m->vertex + 3 * (size_t)v[2];
    int face;
    const ad_vec3 q = closest_on_triangle(pl, v3(va[0], va[1], va[2]), v3(vb[0], vb[1], vb[2]),
                                          v3(vc[0], vc[1], vc[2]), &face);
    const ad_vec3 d = v3_sub(pl, q);
    const double s = v3_norm(d);
    if (!(s < r))
        return 0;
    const ad_vec3 fn = v3(m->normal[3 * (size_t)t], m->normal[3 * (size_t)t + 1], m->normal[3 * (size_t)t + 2]);
    c->q = q;
    c->tri = t;
    if (face && v3_dot(d, fn) < 0) {
        c->n = fn;
        c->overlap = r + s;
    } else if (s > 1e-12 * r) {
        c->n = v3_scale(d, 1.0 / s);
        c->overlap = r - s;
    } else {
        c->n = fn;
        c->overlap = r;
    }
    return 1;
}

/* sin 10°: a second contact with one mesh needs the surface to turn towards the particle by
 * more than about this between the two contact points */
#define AD_MESH_CONCAVE_SIN 0.17364817766693033

/* 1 if candidate c is a separate contact from the accepted contact a: each contact point
 * lies clearly in front of the other's tangent plane (a concave crease or a second part of
 * the mesh). A convex solid's other surface points all lie behind or on the tangent plane at
 * the closest point, and coplanar triangles, shared edges and vertices give points on it. */
static int separate(const mesh_cand *a, const mesh_cand *c)
{
    const ad_vec3 d = v3_sub(c->q, a->q);
    const double l = v3_norm(d);
    return v3_dot(a->n, d) > AD_MESH_CONCAVE_SIN * l && -v3_dot(c->n, d) > AD_MESH_CONCAVE_SIN * l &&
           l > 0;
}

/* Mesh contacts: greedy by depth. Pass k scans the triangles for the deepest candidate that
 * is separate from the k contacts accepted so far (ties: lowest triangle index), until none
 * is left or six are accepted. So a particle touching a convex part, a flat patch of several
 * triangles, or a shared edge or vertex gets one contact (the nearest feature); a particle
 * in a concave crease gets one per face. Feature ids are 0, 1, … in depth order. */
static int mesh_contacts(const ad_wall *w, ad_vec3 pl, double r, ad_wall_hit hits[6])
{
    const ad_mesh *m = w->shape.mesh;
    mesh_cand acc[6];
    int na = 0;
    while (na < 6) {
        mesh_cand best = {{0, 0, 0}, {0, 0, 0}, 0.0, 0};
        int found = 0;
        for (uint32_t t = 0; t < (uint32_t)m->n_triangles; t++) {
            mesh_cand c;
            if (!mesh_candidate(m, t, pl, r, &c))
                continue;
            if (found && !(c.overlap > best.overlap))
                continue;
            int ok = 1;
            for (int k = 0; k < na && ok; k++)
                ok = c.tri != acc[k].tri && separate(&acc[k], &c);
            if (ok) {
                best = c;
                found = 1;
            }
        }
        if (!found)
            break;
        acc[na++] = best;
    }
    for (int k = 0; k < na; k++) {
        hits[k].feature = k;
        hits[k].n = rot_apply(w->shape.rot, acc[k].n);
        hits[k].overlap = acc[k].overlap;
        hits[k].point = v3_add(w->point, rot_apply(w->shape.rot, acc[k].q));
        hits[k].curvature_radius = 0.0;
    }
    return na;
}

int ad_shape_contacts(const ad_wall *w, ad_vec3 x, double r, ad_wall_hit hits[6])
{
    const ad_shape *s = &w->shape;
    const ad_vec3 pl = rot_apply_t(s->rot, v3_sub(x, w->point));
    /* bounding box of the solid, grown by the radius */
    if (pl.x <= s->lo.x - r || pl.x >= s->hi.x + r || pl.y <= s->lo.y - r || pl.y >= s->hi.y + r ||
        pl.z <= s->lo.z - r || pl.z >= s->hi.z + r)
        return 0;
    switch (s->def.type) {
    case AD_SHAPE_ROD:
    case AD_SHAPE_DISK:
    case AD_SHAPE_CAP:
        return revolved_hit(w, pl, r, hits);
    case AD_SHAPE_BOX:
        return box_hit(w, pl, r, hits);
    case AD_SHAPE_MESH:
        return mesh_contacts(w, pl, r, hits);
    }
    return 0;
}

/* ---- public calls ---- */
static int pos_finite(double v) { return v > 0 && isfinite(v); }

static ad_status check_shape(ad_bed *b, const ad_shape_def *d)
{
    if (d->material < 0 || d->material >= b->n_mat)
        return ad_fail(&b->err, AD_ERR_INVALID, "shape: material = %d; must be in 0..%d",
                       d->material, b->n_mat - 1);
    switch (d->type) {
    case AD_SHAPE_ROD:
        if (!pos_finite(d->radius_m))
            return ad_fail(&b->err, AD_ERR_INVALID, "shape (rod): radius_m = %g m; must be > 0", d->radius_m);
        if (!pos_finite(d->length_m))
            return ad_fail(&b->err, AD_ERR_INVALID, "shape (rod): length_m = %g m; must be > 0", d->length_m);
        if (d->tip == AD_TIP_CONE && !(d->tip_length_m > 0 && d->tip_length_m <= d->length_m))
            return ad_fail(&b->err, AD_ERR_INVALID,
                           "shape (rod): tip_length_m = %g m; a cone tip needs 0 < tip_length_m <= length_m = %g m",
                           d->tip_length_m, d->length_m);
        if (d->tip == AD_TIP_HEMISPHERE && !(d->length_m >= d->radius_m))
            return ad_fail(&b->err, AD_ERR_INVALID,
                           "shape (rod): length_m = %g m; a hemisphere tip needs length_m >= radius_m = %g m",
                           d->length_m, d->radius_m);
        if (d->tip != AD_TIP_FLAT && d->tip != AD_TIP_CONE && d->tip != AD_TIP_HEMISPHERE)
            return ad_fail(&b->err, AD_ERR_INVALID,
                           "shape (rod): tip = %d; must be 0 (flat), 1 (cone) or 2 (hemisphere)", (int)d->tip);
        break;
    case AD_SHAPE_DISK:
        if (!pos_finite(d->radius_m))
            return ad_fail(&b->err, AD_ERR_INVALID, "shape (disk): radius_m = %g m; must be > 0", d->radius_m);
        if (!pos_finite(d->length_m))
            return ad_fail(&b->err, AD_ERR_INVALID, "shape (disk): length_m (thickness) = %g m; must be > 0",
                           d->length_m);
        break;
    case AD_SHAPE_CAP:
        if (!pos_finite(d->sphere_radius_m))
            return ad_fail(&b->err, AD_ERR_INVALID, "shape (cap): sphere_radius_m = %g m; must be > 0",
                           d->sphere_radius_m);
        if (!(d->cap_height_m > 0 && d->cap_height_m <= d->sphere_radius_m))
            return ad_fail(&b->err, AD_ERR_INVALID,
                           "shape (cap): cap_height_m = %g m; must be in (0, sphere_radius_m = %g m]",
                           d->cap_height_m, d->sphere_radius_m);
        break;
    case AD_SHAPE_BOX:
        if (!pos_finite(d->half_extent_m.x) || !pos_finite(d->half_extent_m.y) ||
            !pos_finite(d->half_extent_m.z))
            return ad_fail(&b->err, AD_ERR_INVALID,
                           "shape (box): half_extent_m = (%g, %g, %g) m; every component must be > 0",
                           d->half_extent_m.x, d->half_extent_m.y, d->half_extent_m.z);
        break;
    case AD_SHAPE_MESH:
        if (!d->mesh)
            return ad_fail(&b->err, AD_ERR_INVALID, "shape (mesh): mesh is NULL");
        if (d->mesh->n_triangles < 1)
            return ad_fail(&b->err, AD_ERR_INVALID, "shape (mesh): mesh has 0 triangles; needs >= 1");
        break;
    default:
        return ad_fail(&b->err, AD_ERR_INVALID, "shape: type = %d; must be 1..5", (int)d->type);
    }
    return AD_OK;
}

static ad_status shape_index_ok(const ad_bed *b, int wall, const char *who)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "%s: bed is NULL", who);
    if (wall < 0 || wall >= b->n_wall)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_INVALID, "%s: wall = %d; must be in 0..%d", who,
                       wall, b->n_wall - 1);
    if (b->wall[wall].def.type != AD_WALL_SHAPE)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_INVALID, "%s: wall %d is not a shape", who, wall);
    return AD_OK;
}

ad_status ad_bed_add_shape(ad_bed *b, const ad_shape_def *d, ad_vec3 position, ad_quat q, int *id)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_add_shape: bed is NULL");
    if (!d)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_add_shape: def is NULL");
    AD_TRY(check_shape(b, d));
    if (!v3_isfinite(position))
        return ad_fail(&b->err, AD_ERR_INVALID, "shape: position not finite");
    AD_TRY(check_quat(&b->err, "shape", &q));
    if (b->n_wall >= AD_MAX_WALLS)
        return ad_fail(&b->err, AD_ERR_CAPACITY, "bed: %d walls already; at most %d", b->n_wall,
                       AD_MAX_WALLS);
    ad_mesh *mesh = NULL;
    if (d->type == AD_SHAPE_MESH && !(mesh = ad_mesh_copy(d->mesh)))
        return ad_fail(&b->err, AD_ERR_NOMEM, "shape: no memory to copy the mesh");
    ad_wall *w = &b->wall[b->n_wall];
    memset(w, 0, sizeof *w);
    w->def = ad_wall_def_default();
    w->def.type = AD_WALL_SHAPE;
    w->def.material = d->material;
    w->def.point_m = position;
    w->point = position;
    w->axis = v3(0, 0, 1);
    w->enabled = 1;
    ad_shape *s = &w->shape;
    s->def = *d;
    s->mesh = mesh;
    s->def.mesh = mesh;
    s->q = q;
    quat_to_mat(q, s->rot);
    shape_setup(s);
    if (id)
        *id = b->n_wall;
    b->n_wall++;
    b->forces_valid = 0;
    return AD_OK;
}

ad_status ad_bed_shape_set_pose(ad_bed *b, int wall, ad_vec3 position, ad_quat q, ad_vec3 v,
                                ad_vec3 omega)
{
    AD_TRY(shape_index_ok(b, wall, "ad_bed_shape_set_pose"));
    if (!v3_isfinite(position) || !v3_isfinite(v) || !v3_isfinite(omega))
        return ad_fail(&b->err, AD_ERR_INVALID, "shape %d: position, velocity or angular velocity not finite",
                       wall);
    AD_TRY(check_quat(&b->err, "shape", &q));
    ad_wall *w = &b->wall[wall];
    ad_shape *s = &w->shape;
    /* no surface point moved further than |Δx| + Δθ × bounding radius (chord ≤ arc) */
    b->wall_drift += v3_norm(v3_sub(position, w->point)) + quat_angle_between(s->q, q) * s->bound_radius;
    w->point = position;
    s->q = q;
    quat_to_mat(q, s->rot);
    s->velocity = v;
    s->omega = omega;
    return AD_OK;
}

ad_status ad_bed_shape_pose(const ad_bed *b, int wall, ad_vec3 *position, ad_quat *q)
{
    AD_TRY(shape_index_ok(b, wall, "ad_bed_shape_pose"));
    if (position)
        *position = b->wall[wall].point;
    if (q)
        *q = b->wall[wall].shape.q;
    return AD_OK;
}

ad_status ad_bed_set_step_hook(ad_bed *b, ad_step_hook hook, void *user)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_step_hook: bed is NULL");
    b->hook = hook;
    b->hook_user = hook ? user : NULL;
    return AD_OK;
}
