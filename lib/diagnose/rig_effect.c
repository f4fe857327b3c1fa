/* The catalogue's effects as rig simulator options (diagnose_rig.h): what the proof plants
 * and what a final DEM run at fitted values switches on. */
#include <math.h>

#include "anchordem/diagnose_rig.h"
#include "common/error.h"
#include "common/vec3.h"

static ad_status bad(int effect, int k, double v, const char *range)
{
    ad_effect_param info;
    const char *name = ad_effect_param_info(effect, k, &info) == AD_OK ? info.name : "?";
    return ad_fail(NULL, AD_ERR_INVALID, "rig effect %s: %s = %g; must be %s", ad_effect_name(effect),
                   name, v, range);
}

/* A compliance the mounts can take: 0 (rigid) or positive with a finite stiffness 1/c. */
static int compliance_valid(double c)
{
    return c == 0 || (c > 0 && isfinite(1.0 / c));
}

ad_status ad_rig_set_effect(ad_rig_def *rig, ad_sensor_def *sensor, int effect, const double *p)
{
    if (!rig || !p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_set_effect: NULL argument");
    for (int k = 0; k < ad_effect_param_count(effect); k++)
        if (!isfinite(p[k]))
            return bad(effect, k, p[k], "finite");
    if ((effect == AD_EFFECT_SENSOR || effect == AD_EFFECT_DELAY) && !sensor)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_set_effect: effect %s needs the sensor",
                       ad_effect_name(effect));
    switch (effect) {
    case AD_EFFECT_SENSOR:
        if (!(p[1] > 0))
            return bad(effect, 1, p[1], "> 0");
        sensor->offset_N = p[0];
        sensor->gain = p[1];
        return AD_OK;
    case AD_EFFECT_DELAY:
        if (!(p[0] >= 0))
            return bad(effect, 0, p[0], ">= 0");
        sensor->delay_s = p[0];
        return AD_OK;
    case AD_EFFECT_ROPE:
        if (!(p[0] > 0))
            return bad(effect, 0, p[0], "> 0");
        if (!(p[1] >= 0))
            return bad(effect, 1, p[1], ">= 0");
        rig->rope_stiffness_N_m *= p[0];
        rig->rope_slack_m = p[1];
        /* the pull long enough to reach the states the model's reaches: a state at tension F
           and displacement x comes at t = (slack + x + F/k)/v, so at most 1/f as late on a rope
           f as stiff, and slack/v later with the slack (a rope 0.05 as stiff at test scale
           peaks after the model's 0.1 s); a run still ends when the anchors are out */
        if (p[0] < 1)
            rig->max_time_s /= p[0];
        if (rig->rope_speed_m_s > 0)
            rig->max_time_s += p[1] / rig->rope_speed_m_s;
        return AD_OK;
    case AD_EFFECT_ANCHOR_COMPLIANCE: {
        if (!compliance_valid(p[0]))
            return bad(effect, 0, p[0], "0 (rigid mounts) or a positive normal number");
        ad_probe_def *pd = &rig->probe;
        if (p[0] == 0) {
            pd->anchor_joint_stiffness_N_m = pd->anchor_joint_damping_N_s_m = 0;
            return AD_OK;
        }
        /* the two mounts carry the pull in parallel: probe compliance c = 1 / (2 k) */
        const double k = 1.0 / (2.0 * p[0]);
        pd->anchor_joint_stiffness_N_m = k;
        pd->anchor_joint_damping_N_s_m = 0.3 * sqrt(2.0 * k * pd->body_mass_kg);
        return AD_OK;
    }
    case AD_EFFECT_ANCHOR_BENDING: {
        if (!compliance_valid(p[0]))
            return bad(effect, 0, p[0], "0 (rigid in rotation) or a positive normal number");
        ad_probe_def *pd = &rig->probe;
        if (p[0] == 0) {
            pd->anchor_joint_rot_stiffness_Nm_rad = pd->anchor_joint_rot_damping_Nm_s_rad = 0;
            return AD_OK;
        }
        /* each anchor turns about its root on k_r = 1/c, damped at 0.3 of critical for the
           rod about its root: I = m (L²/3 + r²/4), m = ρ π r² L, L = stickout + depth (the
           rod as built, lib/probe/builder.c) */
        const double kr = 1.0 / p[0], r = 0.5 * pd->anchor_diameter_m;
        const double len = pd->anchor_stickout_m + pd->anchor_depth_m;
        const double m = pd->anchor_density_kg_m3 * AD_PI * r * r * len;
        const double inertia = m * (len * len / 3.0 + r * r / 4.0);
        pd->anchor_joint_rot_stiffness_Nm_rad = kr;
        pd->anchor_joint_rot_damping_Nm_s_rad = 0.3 * 2.0 * sqrt(kr * inertia);
        /* the pull long enough to pass the peak: at the lever L = stickout + depth/2 (root to
           the middle of the embedded part) the two joints in parallel add c L²/2 in series
           with the rope, so a state at tension F comes up to 1 + k_rope c L²/2 times as late
           (a joint of 17 N m/rad at 30 mm ended at its peak within the model's 0.1 s) */
        const double lever = pd->anchor_stickout_m + 0.5 * pd->anchor_depth_m;
        rig->max_time_s *= 1.0 + rig->rope_stiffness_N_m * p[0] * lever * lever / 2.0;
        return AD_OK;
    }
    case AD_EFFECT_BEARING:
        if (!(p[0] >= 0))
            return bad(effect, 0, p[0], ">= 0");
        if (!(p[1] >= 0))
            return bad(effect, 1, p[1], ">= 0");
        rig->bearing_coulomb = p[0];
        rig->bearing_viscous_N_s_m = p[1];
        return AD_OK;
    case AD_EFFECT_TILT:
        if (!(fabs(p[0]) <= 10))
            return bad(effect, 0, p[0], "in [-10, 10] deg");
        rig->tilt_deg = p[0];
        return AD_OK;
    case AD_EFFECT_RATE:
        if (!(p[0] > 0))
            return bad(effect, 0, p[0], "> 0");
        rig->soil.bond.damping_ratio *= p[0];
        return AD_OK;
    case AD_EFFECT_CLEARANCE:
        if (!(p[0] >= 0 && p[0] < 0.5 * rig->probe.anchor_diameter_m))
            return bad(effect, 0, p[0], "in [0, anchor radius)");
        rig->bed.clearance_m = p[0];
        return AD_OK;
    case AD_EFFECT_SITE_STRENGTH:
        if (!(p[0] > 0 && p[0] <= 10))
            return bad(effect, 0, p[0], "in (0, 10]");
        rig->bed.site_strength_factor[1] = p[0];
        return AD_OK;
    default:
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_set_effect: effect = %d; must be in 0..%d", effect,
                       AD_EFFECT_COUNT - 1);
    }
}
