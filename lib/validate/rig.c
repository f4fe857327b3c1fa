/* The validation rig's set-up: defaults per scale, preparation of the gypsum wall around a
 * two-leg probe, the planar joint of the air-floating platform, and the trial template
 * (docs/validation.md). */
#include <math.h>
#include <string.h>

#include "anchordem/validate.h"
#include "common/error.h"
#include "common/vec3.h"

ad_status ad_rig_def_init(ad_rig_def *d, ad_scale scale, const ad_material_record *soil,
                          double depth_m)
{
    if (!d || !soil)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_def_init: NULL argument");
    if (scale < AD_SCALE_TEST || scale > AD_SCALE_PAPER)
        return ad_fail(NULL, AD_ERR_INVALID, "rig: scale = %d; must be 0 (test), 1 (demo), 2 (paper)",
                       (int)scale);
    if (!(depth_m > 0 && depth_m <= 0.1))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: depth_m = %g; must be in (0, 0.1] m", depth_m);
    if (!soil->has_bond)
        return ad_fail(NULL, AD_ERR_INVALID, "rig: material '%s' has no bond parameters", soil->name);
    memset(d, 0, sizeof *d);
    d->scale = scale;
    d->soil = *soil;
    d->steel = (ad_material_def){.shear_modulus_Pa = 7.9e10, .poisson_ratio = 0.3, .density_kg_m3 = 7850};
    /* the paper's rig: gypsum, two anchors at 45°, Ø 4 mm cylinders (flat ends), 2 mm grains
       near the anchors. The probe simulator's size is not given: a body whose footpads stand
       80 mm apart (our choice). Its mass is scaled down to 1 kg, a standard device for a
       quasi-static DEM load: pulled through a rope of stiffness k at speed v, a mass m adds
       an inertial swing of up to v sqrt(k m) to the rope force, which the pull reports
       (docs/validation.md) */
    const double rf = 0.002, dia = 0.004, incl = 45.0;
    /* test: one grain layer of fine grains around each rod, coarser elsewhere, a fast pull:
       seconds per test. demo and paper: the study's fine zone (2 diameters + 2 fine radii) */
    double rc = 0.010, speed = 0.01, tmax = 0.5, zone = 2 * dia + 2 * rf, settle = 0.1;
    if (scale == AD_SCALE_TEST)
        rc = 0.008, speed = 0.1, tmax = 0.1, zone = 0.5 * dia + 2 * rf, settle = 0.05;
    else if (scale == AD_SCALE_DEMO)
        speed = 0.02, tmax = 0.25;
    ad_probe_def *p = &d->probe;
    *p = ad_probe_def_default();
    p->legs = 2;
    p->leg1_azimuth_deg = 0.0;
    p->footprint_radius_m = 0.04;
    p->body_half_extent_m = v3(0.03, 0.03, 0.015);
    p->body_mass_kg = 1.0;
    p->com_height_m = 0.05;
    p->footpad_radius_m = 0.01;
    p->footpad_thickness_m = 0.005;
    p->footpad_mass_kg = 0.05;
    p->anchor_diameter_m = dia;
    p->anchor_depth_m = depth_m;
    p->anchor_stickout_m = 0.012;
    p->anchor_inclination_deg = incl;
    p->anchor_inward = 1;
    p->anchor_tip = AD_TIP_FLAT;
    /* the paper's DEM probe is rigid (its test rig is not: the lab's compliance is one of the
       effects the diagnosis looks for) */
    p->anchor_joint_stiffness_N_m = 0.0;
    p->anchor_joint_rot_stiffness_Nm_rad = 0.0;
    p->body_material = p->footpad_material = p->anchor_material = 1;
    ad_anchor_bed_def *b = &d->bed;
    *b = ad_anchor_bed_def_default();
    b->material = 0;
    b->wall_material = 1;
    b->fine = ad_radius_constant(rf);
    b->coarse = ad_radius_constant(rc);
    b->fine_zone_radius_m = zone;
    b->half_width_m = p->footprint_radius_m + p->footpad_radius_m + (scale == AD_SCALE_TEST ? 2 : 3) * rc;
    const double tip_depth = (depth_m + 4 * rf) * sin(incl * AD_PI / 180.0);
    b->depth_m = fmax(tip_depth + 4 * rc, 6 * rc);
    b->clearance_m = 0.0;
    b->settle_time_s = settle;
    /* the wall's genesis, as the calibration specimen's (lib/calib/compression.c): its bonds
       form in a packing compacted to the genesis pressure p_g = 0.005 min(σ_c, τ_c). Here
       the compaction is by weight: prep gravity g_p = p_g / (ρ φ D/2) brings the vertical
       stress at the wall's mid-depth D/2 to p_g (at least 1 g). Without it the grains only
       touch the wished-in-place rods, a settled bed forms about one bond per grain, and the
       rods slide out against nothing (docs/validation.md §5). The bonded wall then rests at
       1 g, and keeps 1 g during a test (the direction of a 10 MPa cast's self-weight does not
       matter to it; the platform's gravity acts on the probe alone). */
    const double pg = 0.005 * fmin(soil->bond.critical_normal_stress_Pa, soil->bond.critical_shear_stress_Pa);
    const double gp = pg / (soil->material.density_kg_m3 * b->solid_fraction * 0.5 * b->depth_m);
    b->prep_gravity_m_s2 = v3(0, 0, -fmax(9.81, gp));
    b->rest_gravity_m_s2 = v3(0, 0, -9.81);
    d->platform_gravity_m_s2 = 9.81;
    d->tilt_deg = 0.0;
    d->rope_stiffness_N_m = 2e5;
    d->rope_speed_m_s = speed;
    d->sample_rate_Hz = 2000.0;
    d->max_time_s = tmax;
    d->critical = ad_critical_def_default();
    d->critical.resolution_N = scale == AD_SCALE_TEST ? 40.0 : 10.0;
    d->hold_after_s = scale == AD_SCALE_TEST ? 0.015 : 0.03;
    d->hold_s = scale == AD_SCALE_TEST ? 0.01 : 0.02;
    /* demo and paper: steps risen over a few ring periods (a sudden step overshoots and
       fails at a third of the quasi-static capacity, docs/validation.md §2); test: sudden,
       as fast as its pull (0.1 m/s, an inertial swing of 47 N: neither is quasi-static) */
    d->step_rise_s = scale == AD_SCALE_TEST ? 0.0 : 0.02;
    d->critical.ramp_rate_N_s = 5000.0;
    d->critical.max_N = 5000.0;
    return AD_OK;
}

ad_status ad_rig_def_from_recording(ad_rig_def *d, ad_scale scale, const ad_material_record *soil,
                                    const ad_recording *rec)
{
    if (!d || !soil || !rec)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_def_from_recording: NULL argument");
    double depth;
    if (!ad_recording_meta(rec, "depth_m"))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: the recording has no depth_m metadata");
    AD_TRY(ad_recording_meta_double(rec, "depth_m", &depth));
    AD_TRY(ad_rig_def_init(d, scale, soil, depth));
    if (ad_recording_meta(rec, "inclination_deg"))
        AD_TRY(ad_recording_meta_double(rec, "inclination_deg", &d->probe.anchor_inclination_deg));
    if (ad_recording_meta(rec, "anchor_diameter_m"))
        AD_TRY(ad_recording_meta_double(rec, "anchor_diameter_m", &d->probe.anchor_diameter_m));
    return AD_OK;
}

static ad_status check_def(const ad_rig_def *d)
{
    if (d->probe.legs != 2)
        return ad_fail(NULL, AD_ERR_INVALID, "rig: probe.legs = %d; the rig carries 2", d->probe.legs);
    if (!(d->platform_gravity_m_s2 >= 0) || !isfinite(d->platform_gravity_m_s2))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: platform_gravity_m_s2 = %g; must be >= 0",
                       d->platform_gravity_m_s2);
    if (!(fabs(d->tilt_deg) <= 10.0))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: tilt_deg = %g; must be in [-10, 10]", d->tilt_deg);
    if (!(d->bearing_coulomb >= 0) || !isfinite(d->bearing_coulomb) || !(d->bearing_viscous_N_s_m >= 0) ||
        !isfinite(d->bearing_viscous_N_s_m) || !(d->rope_slack_m >= 0) || !isfinite(d->rope_slack_m))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "rig: bearing_coulomb = %g, bearing_viscous_N_s_m = %g, rope_slack_m = %g; "
                       "each must be >= 0", d->bearing_coulomb, d->bearing_viscous_N_s_m, d->rope_slack_m);
    if (!(d->rope_stiffness_N_m > 0) || !isfinite(d->rope_stiffness_N_m))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: rope_stiffness_N_m = %g; must be > 0",
                       d->rope_stiffness_N_m);
    if (!(d->rope_speed_m_s > 0) || !isfinite(d->rope_speed_m_s))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: rope_speed_m_s = %g; must be > 0", d->rope_speed_m_s);
    if (!(d->sample_rate_Hz > 0) || !isfinite(d->sample_rate_Hz))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: sample_rate_Hz = %g; must be > 0", d->sample_rate_Hz);
    if (!(d->hold_after_s >= 0) || !(d->hold_s > 0) || !isfinite(d->hold_after_s) || !isfinite(d->hold_s))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: hold_after_s = %g (>= 0), hold_s = %g (> 0)",
                       d->hold_after_s, d->hold_s);
    if (!(d->max_time_s > 0) || !isfinite(d->max_time_s))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: max_time_s = %g; must be > 0", d->max_time_s);
    if (!(d->step_rise_s >= 0) || !(d->step_rise_s < d->max_time_s))
        return ad_fail(NULL, AD_ERR_INVALID, "rig: step_rise_s = %g; must be in [0, max_time_s = %g)",
                       d->step_rise_s, d->max_time_s);
    return AD_OK;
}

ad_status ad_rig_prepare(const ad_rig_def *d, ad_bed **bed_out, ad_probe **probe_out,
                         ad_insert_report *rep)
{
    if (!d || !bed_out || !probe_out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_prepare: NULL argument");
    *bed_out = NULL;
    *probe_out = NULL;
    AD_TRY(check_def(d));
    ad_bed *bed;
    AD_TRY(ad_soil_bed_create(&d->soil, &d->steel, d->threads, &bed));
    ad_status st;
    ad_anchor_bed_def b = d->bed;
    b.bond = &d->soil.bond;
    ad_probe *p0 = NULL, *p = NULL;
    ad_bed *b1 = NULL;
    if ((st = ad_probe_insert(bed, &b, &d->probe, &p0, rep)) != AD_OK) {
        ad_bed_destroy(bed);
        return st;
    }
    /* the platform: a planar joint on a fresh copy (joints cannot be added to the probe that
       was stepped during the insertion) */
    st = ad_probe_clone_attached(p0, &b1, &p);
    ad_probe_destroy(p0);
    ad_bed_destroy(bed);
    if (st != AD_OK)
        return st;
    ad_probe_parts pt;
    ad_body_state s;
    st = ad_probe_parts_get(p, &pt);
    if (st == AD_OK)
        st = ad_probe_body_state(p, pt.body, &s);
    if (st == AD_OK) {
        ad_joint_def j = ad_joint_def_default();
        j.type = AD_JOINT_PLANAR;
        j.body_a = pt.body;
        j.body_b = -1;
        j.anchor_m = s.position_m;
        j.axis = v3(0, 1, 0);
        if ((st = ad_probe_add_joint(p, &j, NULL)) != AD_OK)
            st = ad_fail(NULL, st, "rig: %s", ad_probe_errmsg(p));
    }
    if (st != AD_OK) {
        ad_probe_destroy(p);
        ad_bed_destroy(b1);
        return st;
    }
    *bed_out = b1;
    *probe_out = p;
    return AD_OK;
}

ad_scenario_def ad_rig_scenario(const ad_rig_def *d)
{
    ad_scenario_def s = ad_scenario_def_default();
    const double tilt = d->tilt_deg * AD_PI / 180.0, g = d->platform_gravity_m_s2;
    /* the wall, as it rested bonded (see ad_rig_def_init) */
    s.gravity_m_s2 = v3_norm(d->bed.rest_gravity_m_s2) > 0 ? d->bed.rest_gravity_m_s2 : d->bed.prep_gravity_m_s2;
    s.probe_gravity_own = 1;
    s.probe_gravity_m_s2 = v3(0, -g * cos(tilt), -g * sin(tilt));
    s.sample_interval_s = 1.0 / d->sample_rate_Hz;
    s.stop.max_time_s = d->max_time_s;
    s.stop.fail_anchors_out = 0;       /* both anchors out */
    /* gypsum is brittle: an anchor that has come a fifth of its depth out of its hole has
       failed (and the test need not pull it further) */
    s.stop.anchor_out_fraction = 0.2;
    s.stop.fail_displacement_m = fmax(0.01, d->probe.anchor_depth_m);
    s.threads = d->threads;
    s.bearing_coulomb = d->bearing_coulomb;
    s.bearing_viscous_N_s_m = d->bearing_viscous_N_s_m;
    s.bearing_normal = v3(0, 1, 0);
    s.load.horizontal_deg = 0.0;
    s.load.vertical_deg = 0.0;         /* +z: normal to the wall */
    return s;
}
