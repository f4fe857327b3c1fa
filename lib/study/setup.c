/* The anchoring study's scales: bed, probe, trial and search settings for test, demo and
 * paper scale (docs/study.md), and the preparation of bed and probe from them. */
#include <math.h>
#include <string.h>

#include "anchordem/study.h"
#include "common/error.h"
#include "common/vec3.h"

ad_status ad_scale_parse(const char *name, ad_scale *out)
{
    if (!name || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_scale_parse: NULL argument");
    static const char *names[] = {"test", "demo", "paper"};
    for (int i = 0; i < 3; i++)
        if (strcmp(name, names[i]) == 0) {
            *out = (ad_scale)i;
            return AD_OK;
        }
    return ad_fail(NULL, AD_ERR_INVALID, "scale = '%s'; must be test, demo or paper", name);
}

const char *ad_scale_name(ad_scale s)
{
    return s == AD_SCALE_TEST ? "test" : s == AD_SCALE_DEMO ? "demo" : s == AD_SCALE_PAPER ? "paper" : "?";
}

ad_status ad_anchoring_study_def_init(ad_anchoring_study_def *d, ad_scale scale,
                                      const ad_material_record *soil)
{
    if (!d || !soil)
        return ad_fail(NULL, AD_ERR_NULL, "ad_anchoring_study_def_init: NULL argument");
    if (scale < AD_SCALE_TEST || scale > AD_SCALE_PAPER)
        return ad_fail(NULL, AD_ERR_INVALID, "study: scale = %d; must be 0 (test), 1 (demo), 2 (paper)",
                       (int)scale);
    if (!soil->has_bond)
        return ad_fail(NULL, AD_ERR_INVALID, "study: material '%s' has no bond parameters", soil->name);
    memset(d, 0, sizeof *d);
    d->scale = scale;
    d->soil = *soil;
    d->steel = (ad_material_def){.shear_modulus_Pa = 7.9e10, .poisson_ratio = 0.3, .density_kg_m3 = 7850};
    d->bed = ad_anchor_bed_def_default();
    d->bed.material = 0;
    d->bed.wall_material = 1;
    d->probe = ad_probe_def_default();
    d->probe.body_material = d->probe.footpad_material = d->probe.anchor_material = 1;
    d->critical = ad_critical_def_default();
    d->closure = 1;
    ad_scenario_def *t = &d->critical.trial;
    /* paper scale: the paper's radii (2 mm near anchors, 10 mm elsewhere), 100 mm depth at
       60°; the box holds the 0.2 m footprint with 5 coarse diameters to spare */
    double rf = 0.002, rc = 0.010, depth = 0.1, foot = 0.20, half = 0.30, bed_depth = 0.15;
    double dia = 0.004;
    t->stop.max_time_s = 1.0;
    if (scale == AD_SCALE_DEMO) {
        /* everything halved except the coarse radius (12 mm) and the anchor (kept as wide as
           a fine particle, as in the paper: 2 mm radius anchor, 2 mm radius grains) */
        rf = 0.004, rc = 0.012, depth = 0.05, foot = 0.12, half = 0.19, bed_depth = 0.09, dia = 0.008;
        t->stop.max_time_s = 0.3;
        d->critical.ramp_rate_N_s = 400.0; /* a shorter ramp run: the demo's 20-minute budget */
        /* the demo's forces are about a quarter of the paper's (10–25 N): a 5 N bracket tells
           its directions apart where the paper's 10 N ties them. With trials still moving at
           the limit counted as failing, the 400 N/s ramp fails at 3.6–8.1× the bracket's
           middle (geometric mean 6.0 over the ten directions), not at the elastic 2×: the
           bracket starts from ramp / 6, 22 step trials in all instead of 60 (docs/study.md
           §9.5) */
        d->critical.resolution_N = 5.0;
        d->critical.step_amplification = 6.0;
        d->bed.fine_zone_radius_m = 2 * dia + 2 * rf; /* ~2.5k particles */
    } else if (scale == AD_SCALE_TEST) {
        /* a small, light probe (2 kg) on a ~1.5k-particle bed: seconds per trial */
        rf = 0.005, rc = 0.010, depth = 0.03, foot = 0.07, half = 0.12, bed_depth = 0.055, dia = 0.010;
        t->stop.max_time_s = 0.25;
        d->probe.body_mass_kg = 2.0;
        d->bed.fine_zone_radius_m = 2 * dia + 2 * rf;
    }
    d->bed.fine = ad_radius_constant(rf);
    d->bed.coarse = ad_radius_constant(rc);
    d->bed.half_width_m = half;
    d->bed.depth_m = bed_depth;
    d->bed.settle_time_s = 0.3;
    /* wished in place, as in the paper: no drilled-hole gap. A clearance of even 0.05 fine
       radii removes every grain that settled against the anchor, leaving it in a tunnel with
       no contact, so that it bears nothing until the probe has moved (docs/probe.md, §9) */
    d->bed.clearance_m = 0.0;
    /* anchors that grip: a 2 % radial pre-strain after bonding (the drilled anchor presses on
       the hole's wall: cavity expansion), without which the shaft friction in microgravity is
       nil (0.4 N axial pull-out against 300 N laterally at test scale); docs/probe.md §10 */
    d->bed.anchor_prestrain = 0.02;
    /* "The probe is rigid" (the paper's DEM model): rigid anchor–body connections. With the
       compliant drill mounts (2e5 N/m, 50 N m/rad) each anchor pivots at its root and slides
       out along its hole under a straight pull; docs/study.md §9 */
    d->probe.anchor_joint_stiffness_N_m = 0.0;
    d->probe.anchor_joint_rot_stiffness_Nm_rad = 0.0;
    d->probe.anchor_depth_m = depth;
    d->probe.anchor_diameter_m = dia;
    d->probe.footprint_radius_m = foot;
    d->probe.footpad_radius_m = fmax(0.02, 0.15 * foot);
    d->probe.body_half_extent_m = v3(0.5 * foot, 0.5 * foot, 0.25 * foot);
    d->probe.com_height_m = 0.75 * foot;
    d->probe.anchor_stickout_m = fmax(0.02, 2 * d->probe.footpad_thickness_m);
    /* Table 4 directions: vertical 0 once (it is the same for every horizontal angle) */
    int n = 0;
    d->horizontal_deg[n] = 0.0;
    d->vertical_deg[n++] = 0.0;
    const double hs[3] = {0, 30, 60}, vs[3] = {30, 60, 90};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            d->horizontal_deg[n] = hs[j];
            d->vertical_deg[n++] = vs[i];
        }
    d->n_directions = n;
    return AD_OK;
}

ad_status ad_soil_bed_create(const ad_material_record *soil_rec, const ad_material_def *steel_def,
                             int threads, ad_bed **out)
{
    if (!soil_rec || !steel_def || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_soil_bed_create: NULL argument");
    *out = NULL;
    ad_bed_def bd = ad_bed_def_default();
    bd.threads = threads;
    ad_bed *bed;
    AD_TRY(ad_bed_create(&bd, &bed));
    int soil, steel;
    ad_status st = ad_bed_add_material(bed, &soil_rec->material, &soil);
    if (st == AD_OK)
        st = ad_bed_add_material(bed, steel_def, &steel);
    if (st == AD_OK)
        st = ad_bed_set_contact(bed, soil, soil, &soil_rec->contact);
    if (st == AD_OK)
        st = ad_bed_set_contact(bed, soil, steel, &soil_rec->contact_wall);
    if (st != AD_OK) {
        st = ad_fail(NULL, st, "soil bed: %s", ad_bed_errmsg(bed));
        ad_bed_destroy(bed);
        return st;
    }
    *out = bed;
    return AD_OK;
}

ad_status ad_anchoring_prepare(const ad_anchoring_study_def *d, ad_bed **bed_out, ad_probe **probe_out,
                               ad_insert_report *rep)
{
    if (!d || !bed_out || !probe_out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_anchoring_prepare: NULL argument");
    *bed_out = NULL;
    *probe_out = NULL;
    ad_bed *bed;
    AD_TRY(ad_soil_bed_create(&d->soil, &d->steel, d->threads, &bed));
    ad_status st;
    ad_anchor_bed_def b = d->bed;
    b.bond = &d->soil.bond;
    if (!(v3_norm(b.rest_gravity_m_s2) > 0))
        b.rest_gravity_m_s2 = d->critical.trial.gravity_m_s2;
    ad_probe *p;
    if ((st = ad_probe_insert(bed, &b, &d->probe, &p, rep)) != AD_OK) {
        ad_bed_destroy(bed);
        return st;
    }
    *bed_out = bed;
    *probe_out = p;
    return AD_OK;
}
