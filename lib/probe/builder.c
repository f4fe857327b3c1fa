/* The anchoring probe builder: a body, a footpad on a spherical hinge at the end of each
 * leg, and an anchor on a compliant fixed joint (the drill's flexible connection), wished in
 * place at its inclination and depth. Defaults and their reasons: docs/probe.md. */
#include <math.h>
#include <string.h>

#include "common/error.h"
#include "common/vec3.h"
#include "probe/couple.h"
#include "probe/probe_internal.h"
#include "common/quat.h"

ad_probe_def ad_probe_def_default(void)
{
    ad_probe_def d;
    memset(&d, 0, sizeof d);
    d.legs = 3;
    d.footprint_radius_m = 0.20;
    d.body_half_extent_m = v3(0.10, 0.10, 0.05);
    d.body_mass_kg = 10.0;
    d.com_height_m = 0.15;
    d.footpad_radius_m = 0.03;
    d.footpad_thickness_m = 0.01;
    d.footpad_mass_kg = 0.1;
    d.anchor_diameter_m = 0.004;
    d.anchor_depth_m = 0.1;
    d.anchor_stickout_m = 0.02;
    d.anchor_inclination_deg = 60.0;
    d.anchor_inward = 1;
    d.anchor_tip = AD_TIP_CONE;
    d.anchor_tip_length_m = 0.0; /* 0: = diameter */
    d.anchor_density_kg_m3 = 7850.0;
    d.anchor_joint_stiffness_N_m = 2e5;
    d.anchor_joint_damping_N_s_m = 1000.0; /* ζ ≈ 0.35 for the body (10 kg) on 2e5 N/m */
    d.anchor_joint_rot_stiffness_Nm_rad = 50.0;
    d.anchor_joint_rot_damping_Nm_s_rad = 1.0;
    return d;
}

#define POS(x) ((x) > 0 && isfinite(x))

static ad_status check_def(const ad_probe_def *d)
{
#define REQ(cond, ...)                                                                        \
    do {                                                                                      \
        if (!(cond))                                                                          \
            return ad_fail(NULL, AD_ERR_INVALID, __VA_ARGS__);                                \
    } while (0)
    REQ(d->legs == 2 || d->legs == 3, "probe def: legs = %d; must be 2 or 3", d->legs);
    REQ(v3_isfinite(d->centre_m) && isfinite(d->leg1_azimuth_deg),
        "probe def: centre_m and leg1_azimuth_deg must be finite");
    REQ(POS(d->footprint_radius_m), "probe def: footprint_radius_m = %g; must be > 0",
        d->footprint_radius_m);
    REQ(POS(d->body_half_extent_m.x) && POS(d->body_half_extent_m.y) && POS(d->body_half_extent_m.z),
        "probe def: body_half_extent_m must be > 0 on every axis");
    REQ(POS(d->body_mass_kg), "probe def: body_mass_kg = %g; must be > 0", d->body_mass_kg);
    REQ(d->com_height_m > d->body_half_extent_m.z && isfinite(d->com_height_m),
        "probe def: com_height_m = %g; must exceed the body half height %g (the body clears "
        "the ground)", d->com_height_m, d->body_half_extent_m.z);
    REQ(POS(d->footpad_radius_m), "probe def: footpad_radius_m = %g; must be > 0", d->footpad_radius_m);
    REQ(POS(d->footpad_thickness_m), "probe def: footpad_thickness_m = %g; must be > 0",
        d->footpad_thickness_m);
    REQ(POS(d->footpad_mass_kg), "probe def: footpad_mass_kg = %g; must be > 0", d->footpad_mass_kg);
    REQ(POS(d->anchor_diameter_m), "probe def: anchor_diameter_m = %g; must be > 0", d->anchor_diameter_m);
    REQ(POS(d->anchor_depth_m), "probe def: anchor_depth_m = %g; must be > 0", d->anchor_depth_m);
    REQ(d->anchor_stickout_m >= d->footpad_thickness_m && isfinite(d->anchor_stickout_m),
        "probe def: anchor_stickout_m = %g; must be >= footpad_thickness_m = %g (the joint sits "
        "above the footpad)", d->anchor_stickout_m, d->footpad_thickness_m);
    REQ(d->anchor_inclination_deg > 0 && d->anchor_inclination_deg <= 90,
        "probe def: anchor_inclination_deg = %g; must be in (0, 90]", d->anchor_inclination_deg);
    REQ(d->anchor_tip >= AD_TIP_FLAT && d->anchor_tip <= AD_TIP_HEMISPHERE,
        "probe def: anchor_tip = %d; must be 0 (flat), 1 (cone) or 2 (hemisphere)", (int)d->anchor_tip);
    REQ(d->anchor_tip_length_m >= 0 && d->anchor_tip_length_m < d->anchor_depth_m,
        "probe def: anchor_tip_length_m = %g; must be in [0, anchor_depth_m)", d->anchor_tip_length_m);
    REQ(POS(d->anchor_density_kg_m3), "probe def: anchor_density_kg_m3 = %g; must be > 0",
        d->anchor_density_kg_m3);
    REQ(d->body_material >= 0 && d->footpad_material >= 0 && d->anchor_material >= 0,
        "probe def: materials must be bed material indices (>= 0)");
    const double k[6] = {d->anchor_joint_stiffness_N_m, d->anchor_joint_damping_N_s_m,
                         d->anchor_joint_rot_stiffness_Nm_rad, d->anchor_joint_rot_damping_Nm_s_rad,
                         d->footpad_joint_stiffness_N_m, d->footpad_joint_damping_N_s_m};
    for (int i = 0; i < 6; i++)
        REQ(k[i] >= 0 && isfinite(k[i]), "probe def: joint stiffness and damping must be >= 0");
#undef REQ
    return AD_OK;
}

/* Rotation taking +z to the unit vector a. */
static ad_quat quat_z_to(ad_vec3 a)
{
    const ad_vec3 z = v3(0, 0, 1);
    const double c = v3_dot(z, a);
    if (c < -1.0 + 1e-12)
        return (ad_quat){0, 1, 0, 0};
    /* q = (1 + z·a, z × a) normalised: half the angle between z and a */
    const ad_vec3 k = v3_cross(z, a);
    return quat_normalize((ad_quat){1.0 + c, k.x, k.y, k.z});
}

/* Inertia tensor (row-major) of a body with principal moments (it, it, ia) about axis a. */
static void axial_inertia(ad_vec3 a, double it, double ia, double I[9])
{
    const double u[3] = {a.x, a.y, a.z};
    for (int r = 0; r < 3; r++)
        for (int s = 0; s < 3; s++)
            I[3 * r + s] = (r == s ? it : 0.0) + (ia - it) * u[r] * u[s];
}

ad_status ad_probe_build(const ad_probe_def *d, ad_probe **out)
{
    if (!d || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_build: NULL argument");
    *out = NULL;
    AD_TRY(check_def(d));
    ad_probe *p;
    AD_TRY(ad_probe_create(&p));
    ad_probe_couple *c = ad_probe_couple_get(p);
    if (!c) {
        ad_probe_destroy(p);
        return ad_fail(NULL, AD_ERR_NOMEM, "probe: no memory");
    }
    ad_probe_parts *pt = &c->parts;
    memset(pt, 0, sizeof *pt);
    pt->legs = d->legs;
    pt->surface_z_m = d->centre_m.z;
    pt->anchor_depth_m = d->anchor_depth_m;
    ad_status st = AD_OK;
    const ad_quat qid = {1, 0, 0, 0};

    /* body: a solid box unless an inertia tensor is given */
    ad_body_def bd = ad_body_def_default();
    bd.mass_kg = d->body_mass_kg;
    const ad_vec3 h = d->body_half_extent_m;
    int given = 0;
    for (int i = 0; i < 9; i++)
        given |= d->body_inertia_kg_m2[i] != 0.0;
    if (given)
        memcpy(bd.inertia_kg_m2, d->body_inertia_kg_m2, sizeof bd.inertia_kg_m2);
    else {
        memset(bd.inertia_kg_m2, 0, sizeof bd.inertia_kg_m2);
        const double m3 = d->body_mass_kg / 3.0; /* I_xx = m (b² + c²)/3 for half sides */
        bd.inertia_kg_m2[0] = m3 * (h.y * h.y + h.z * h.z);
        bd.inertia_kg_m2[4] = m3 * (h.x * h.x + h.z * h.z);
        bd.inertia_kg_m2[8] = m3 * (h.x * h.x + h.y * h.y);
    }
    bd.position_m = v3_add(d->centre_m, v3(0, 0, d->com_height_m));
    bd.orientation = qid;
    if ((st = ad_probe_add_body(p, &bd, &pt->body)) != AD_OK)
        goto fail;
    ad_shape_def box = ad_shape_def_default();
    box.type = AD_SHAPE_BOX;
    box.material = d->body_material;
    box.half_extent_m = h;
    if ((st = ad_probe_add_shape(p, pt->body, &box, v3(0, 0, 0), qid, &pt->body_shape)) != AD_OK)
        goto fail;

    const double incl = d->anchor_inclination_deg * AD_PI / 180.0;
    const double ra = 0.5 * d->anchor_diameter_m;
    const double len = d->anchor_stickout_m + d->anchor_depth_m;
    const double m_anchor = d->anchor_density_kg_m3 * AD_PI * ra * ra * len;
    double total = d->body_mass_kg;
    for (int k = 0; k < d->legs; k++) {
        const double az = (d->leg1_azimuth_deg + 360.0 * k / d->legs) * AD_PI / 180.0;
        const ad_vec3 e = v3(cos(az), sin(az), 0.0);
        pt->leg_direction[k] = e;
        const ad_vec3 foot = v3_add(d->centre_m, v3_scale(e, d->footprint_radius_m));
        /* footpad: disk whose lower face lies on the surface; hinge at its top centre */
        ad_body_def fd = ad_body_def_default();
        const double rf = d->footpad_radius_m, tf = d->footpad_thickness_m;
        fd.mass_kg = d->footpad_mass_kg;
        axial_inertia(v3(0, 0, 1), fd.mass_kg * (3 * rf * rf + tf * tf) / 12.0,
                      0.5 * fd.mass_kg * rf * rf, fd.inertia_kg_m2);
        fd.position_m = v3_add(foot, v3(0, 0, 0.5 * tf));
        fd.orientation = qid;
        if ((st = ad_probe_add_body(p, &fd, &pt->footpad_body[k])) != AD_OK)
            goto fail;
        ad_shape_def disk = ad_shape_def_default();
        disk.type = AD_SHAPE_DISK;
        disk.material = d->footpad_material;
        disk.radius_m = rf;
        disk.length_m = tf;
        if ((st = ad_probe_add_shape(p, pt->footpad_body[k], &disk, v3(0, 0, 0.5 * tf), qid,
                                     &pt->footpad_shape[k])) != AD_OK)
            goto fail;
        ad_joint_def jf = ad_joint_def_default();
        jf.type = AD_JOINT_SPHERICAL;
        jf.body_a = pt->footpad_body[k];
        jf.body_b = pt->body;
        jf.anchor_m = v3_add(foot, v3(0, 0, tf));
        jf.stiffness_N_m = d->footpad_joint_stiffness_N_m;
        jf.damping_N_s_m = d->footpad_joint_damping_N_s_m;
        if ((st = ad_probe_add_joint(p, &jf, &pt->footpad_joint[k])) != AD_OK)
            goto fail;

        /* anchor: axis into the ground at the inclination, toward (or away from) the centre */
        const double sgn = d->anchor_inward ? -1.0 : 1.0;
        const ad_vec3 a = v3_unit(v3(sgn * cos(incl) * e.x, sgn * cos(incl) * e.y, -sin(incl)));
        pt->anchor_axis[k] = a;
        pt->anchor_entry_m[k] = foot;
        const ad_vec3 root = v3_sub(foot, v3_scale(a, d->anchor_stickout_m));
        ad_body_def ad = ad_body_def_default();
        ad.mass_kg = m_anchor;
        axial_inertia(a, m_anchor * (3 * ra * ra + len * len) / 12.0, 0.5 * m_anchor * ra * ra,
                      ad.inertia_kg_m2);
        const ad_vec3 mid = v3_add(root, v3_scale(a, 0.5 * len));
        pt->anchor_tip_body_m[k] = v3_scale(a, 0.5 * len); /* body frame = world at build */
        ad.position_m = mid;
        ad.orientation = qid;
        if ((st = ad_probe_add_body(p, &ad, &pt->anchor_body[k])) != AD_OK)
            goto fail;
        ad_shape_def rod = ad_shape_def_default();
        rod.type = AD_SHAPE_ROD;
        rod.material = d->anchor_material;
        rod.radius_m = ra;
        rod.length_m = len;
        rod.tip = d->anchor_tip;
        rod.tip_length_m = d->anchor_tip == AD_TIP_CONE
                               ? (d->anchor_tip_length_m > 0 ? d->anchor_tip_length_m
                                                             : d->anchor_diameter_m)
                               : (d->anchor_tip == AD_TIP_HEMISPHERE ? ra : 0.0);
        if ((st = ad_probe_add_shape(p, pt->anchor_body[k], &rod, v3_sub(root, mid), quat_z_to(a),
                                     &pt->anchor_shape[k])) != AD_OK)
            goto fail;
        ad_joint_def ja = ad_joint_def_default();
        ja.type = AD_JOINT_FIXED;
        ja.body_a = pt->anchor_body[k];
        ja.body_b = pt->body;
        ja.anchor_m = root;
        ja.stiffness_N_m = d->anchor_joint_stiffness_N_m;
        ja.damping_N_s_m = d->anchor_joint_damping_N_s_m;
        ja.rot_stiffness_Nm_rad = d->anchor_joint_rot_stiffness_Nm_rad;
        ja.rot_damping_Nm_s_rad = d->anchor_joint_rot_damping_Nm_s_rad;
        if ((st = ad_probe_add_joint(p, &ja, &pt->anchor_joint[k])) != AD_OK)
            goto fail;
        total += d->footpad_mass_kg + m_anchor;
    }
    pt->total_mass_kg = total;
    c->has_parts = 1;
    *out = p;
    return AD_OK;
fail:
    /* keep the probe's message: it names the failing part */
    st = ad_fail(NULL, st, "ad_probe_build: %s", ad_probe_errmsg(p));
    ad_probe_destroy(p);
    return st;
}

ad_status ad_probe_parts_get(const ad_probe *p, ad_probe_parts *out)
{
    if (!p || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_parts_get: NULL argument");
    const ad_probe_couple *c = ad_probe_couple_peek(p);
    if (!c || !c->has_parts)
        return ad_fail(ad_probe_err((ad_probe *)p), AD_ERR_STATE,
                       "probe: not made by ad_probe_build, so it has no parts");
    *out = c->parts;
    return AD_OK;
}

ad_status ad_probe_mass_centre(const ad_probe *p, double *mass, ad_vec3 *com)
{
    if (!p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_mass_centre: probe is NULL");
    double m = 0.0;
    ad_vec3 s = v3(0, 0, 0);
    for (int b = 0; b < ad_probe_body_count(p); b++) {
        ad_body_state bs;
        AD_TRY(ad_probe_body_state(p, b, &bs));
        const double mb = p->body[b].mass;
        m += mb;
        s = v3_add(s, v3_scale(bs.position_m, mb));
    }
    if (mass)
        *mass = m;
    if (com)
        *com = m > 0 ? v3_scale(s, 1.0 / m) : s;
    return AD_OK;
}
