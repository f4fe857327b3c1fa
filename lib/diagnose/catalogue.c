/* The catalogue of candidate effects (docs/diagnosis.md, mismatch.md B4): parameters with
 * units, bounds relative to the baseline, null values; signature, confound and the channel
 * that separates them. Also the names of verdicts and phases. */
#include <math.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

#define T AD_EFFECT_TRANSFORM
#define R AD_EFFECT_RERUN

static const dg_effect_row rows[AD_EFFECT_COUNT] = {
    [AD_EFFECT_SENSOR] = {"sensor", T, 2,
        {{"offset_N", "N", "peak_N", -0.1, 0.1, 0.0, 0}, {"gain", "1", "1", 0.8, 1.25, 1.0, 1}},
        "constant force before contact (offset); proportional error in every phase (gain)",
        "gain vs the baseline's strength scale",
        "anchor1_force_N/anchor2_force_N (the gain does not scale the anchor reactions); the "
        "offset shows at rest (before contact, after the anchors are out: ad_diagnosis_check_at_rest)"},
    [AD_EFFECT_DELAY] = {"delay", T, 1, {{"delay_s", "s", "peak_time_s", 0.0, 0.3, 0.0, 0}},
        "force_N(t) shifted later in time, force against displacement_m shifted in displacement",
        "rope slack (also a late onset)",
        "displacement_m (a sensor lag leaves the displacement onset in place; slack delays it)"},
    [AD_EFFECT_ROPE] = {"rope", T, 2,
        {{"stiffness_factor", "1", "1", 0.05, 20.0, 1.0, 1},
         {"slack_m", "m", "rope_travel_m", 0.0, 0.5, 0.0, 0}},
        "force_N(t) rises more slowly (1/k = 1/k_soil + 1/k_rope), peak later, snap after the "
        "peak when the rope is softer than the softening; force against displacement unchanged",
        "soil stiffness (strength scale, anchor compliance)",
        "displacement_m (the rope is outside the probe: force against displacement unchanged)"},
    [AD_EFFECT_ANCHOR_COMPLIANCE] = {"anchor_compliance", T, 1,
        {{"compliance_m_N", "m/N", "1/stiffness_N_m", 0.0, 3.0, 0.0, 0}},
        "initial stiffness of force against displacement_m lowered, peak displacement shifted "
        "by F_peak/k_a, peak force unchanged",
        "rope stiffness (force against time) and soil stiffness",
        "displacement_m against force_N (the rope does not show there), anchor forces"},
    [AD_EFFECT_BEARING] = {"bearing", T, 2,
        {{"coulomb", "1", "1", 0.0, 0.5, 0.0, 0},
         {"viscous_N_s_m", "N s/m", "peak_N/rope_speed_m_s", 0.0, 0.2, 0.0, 0}},
        "extra force only while the probe moves (after failure mostly), growing with speed",
        "sensor offset (present at rest too), strength scale",
        "a second rope speed; force before contact (zero for the bearing, not for an offset)"},
    [AD_EFFECT_TILT] = {"tilt", T, 1, {{"tilt_deg", "deg", "1", -5.0, 5.0, 0.0, 0}},
        "constant m g sin(tilt) added once the rope is taut (zero before contact, unlike an "
        "offset), also on the residual plateau",
        "sensor offset, bearing friction",
        "force before contact (an offset shows there, a tilt does not); pulls in other directions"},
    [AD_EFFECT_RATE] = {"rate", R, 1, {{"damping_factor", "1", "1", 0.1, 10.0, 1.0, 1}},
        "peak and softening change with the bond damping (loading rate)",
        "strength scale", "tests at a second rope speed"},
    [AD_EFFECT_CLEARANCE] = {"clearance", R, 1, {{"clearance_m", "m", "1", 0.0, 1e-3, 0.0, 0}},
        "lower initial stiffness and peak, more gradual softening",
        "anchor compliance (stiffness) and strength scale (peak)",
        "the shape of the softening branch; displacement_m"},
    [AD_EFFECT_SITE_STRENGTH] = {"site_strength", R, 1,
        {{"anchor2_factor", "1", "1", 0.3, 1.5, 1.0, 1}},
        "asymmetry between anchor1_force_N and anchor2_force_N; peak lowered",
        "strength scale (whole-bed)",
        "anchor1_force_N and anchor2_force_N (only anchor 2 changes)"},
    /* 0.03 rad/(N m) is a joint of 33 N m/rad; the rod's own bending over its 12 mm
       stickout is L/(E I) = 0.005 rad/(N m) for a 4 mm steel rod */
    [AD_EFFECT_ANCHOR_BENDING] = {"anchor_bending", R, 1,
        {{"rot_compliance_rad_N_m", "rad/(N m)", "1", 0.0, 0.03, 0.0, 0}},
        "initial stiffness lowered and the peak changed: an inclined anchor turns at its drill "
        "connection under the pull's moment and presses the bed along another path; the two "
        "anchors load one after the other",
        "anchor compliance (translational: stiffness alone), strength scale, clearance",
        "anchor1_force_N against anchor2_force_N in time; peak displacement against peak force"},
};

const dg_effect_row *dg_effect(int effect)
{
    return effect >= 0 && effect < AD_EFFECT_COUNT ? &rows[effect] : NULL;
}

const char *ad_effect_name(int effect)
{
    if (effect == AD_EFFECT_NONE)
        return "none";
    if (effect == AD_EFFECT_OUT_OF_CATALOGUE)
        return "out_of_catalogue";
    const dg_effect_row *r = dg_effect(effect);
    return r ? r->name : "?";
}

ad_effect_kind ad_effect_kind_of(int effect)
{
    const dg_effect_row *r = dg_effect(effect);
    return r ? r->kind : AD_EFFECT_TRANSFORM;
}

int ad_effect_banked(int effect)
{
    return dg_effect(effect) && (ad_effect_kind_of(effect) == AD_EFFECT_RERUN || effect == AD_EFFECT_ROPE);
}

int ad_effect_param_count(int effect)
{
    const dg_effect_row *r = dg_effect(effect);
    return r ? r->np : 0;
}

ad_status ad_effect_param_info(int effect, int k, ad_effect_param *out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_effect_param_info: out is NULL");
    const dg_effect_row *r = dg_effect(effect);
    if (!r)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_effect_param_info: effect = %d; must be in 0..%d",
                       effect, AD_EFFECT_COUNT - 1);
    if (k < 0 || k >= r->np)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_effect_param_info: k = %d; effect %s has %d parameter(s)",
                       k, r->name, r->np);
    *out = r->p[k];
    return AD_OK;
}

const char *ad_effect_signature(int effect)
{
    const dg_effect_row *r = dg_effect(effect);
    return r ? r->signature : "";
}
const char *ad_effect_confound(int effect)
{
    const dg_effect_row *r = dg_effect(effect);
    return r ? r->confound : "";
}
const char *ad_effect_discriminator(int effect)
{
    const dg_effect_row *r = dg_effect(effect);
    return r ? r->discriminator : "";
}

double dg_reference_value(const char *reference, const dg_ref *ref, const dg_rig *rig)
{
    if (!strcmp(reference, "peak_N"))
        return ref->peak_N;
    if (!strcmp(reference, "peak_time_s"))
        return ref->peak_time_s;
    if (!strcmp(reference, "peak_displacement_m"))
        return ref->peak_x_m;
    if (!strcmp(reference, "rope_travel_m"))
        return rig->v_rope * ref->peak_time_s;
    if (!strcmp(reference, "1/stiffness_N_m"))
        return ref->k0_N_m > 0 ? 1.0 / ref->k0_N_m : NAN;
    if (!strcmp(reference, "peak_N/rope_speed_m_s"))
        return ref->peak_N / rig->v_rope;
    return 1.0;
}

const char *ad_verdict_name(int verdict)
{
    static const char *const names[] = {"no_mismatch", "explained", "ambiguous", "unexplained"};
    return verdict >= 0 && verdict <= 3 ? names[verdict] : "?";
}

const char *ad_phase_name(int phase)
{
    static const char *const names[] = {"toe", "loading", "peak", "softening", "residual"};
    return phase >= 0 && phase < AD_PHASE_COUNT ? names[phase] : "?";
}

ad_diag_rig ad_diag_rig_default(void)
{
    return (ad_diag_rig){.probe_mass_kg = 0.0, .gravity_m_s2 = 9.81, .rope_stiffness_N_m = 0.0,
                         .rope_speed_m_s = 0.0, .bearing_v0_m_s = 1e-4};
}

/* A rig quantity: the def's value if > 0, else metadata key of a, else of b. */
static ad_status rig_value(double given, const char *key, const ad_recording *a,
                           const ad_recording *b, int required, double *out)
{
    *out = 0.0;
    if (given > 0 && isfinite(given)) {
        *out = given;
        return AD_OK;
    }
    const ad_recording *src[2] = {a, b};
    for (int k = 0; k < 2; k++)
        if (src[k] && ad_recording_meta(src[k], key)) {
            double v;
            if (ad_recording_meta_double(src[k], key, &v) == AD_OK && v > 0 && isfinite(v)) {
                *out = v;
                return AD_OK;
            }
        }
    if (required)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "diagnosis: rig %s unknown; set ad_diag_rig (> 0) or the recording's %s "
                       "metadata (> 0)", key, key);
    return AD_OK;
}

ad_status dg_rig_check(const ad_diag_rig *def)
{
    if (!(def->gravity_m_s2 >= 0) || !isfinite(def->gravity_m_s2) || !(def->bearing_v0_m_s > 0) ||
        !isfinite(def->bearing_v0_m_s) || !(def->probe_mass_kg >= 0) || !(def->rope_stiffness_N_m >= 0) ||
        !(def->rope_speed_m_s >= 0))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "diagnosis rig: gravity_m_s2 = %g (>= 0), bearing_v0_m_s = %g (> 0), "
                       "probe_mass_kg = %g, rope_stiffness_N_m = %g, rope_speed_m_s = %g (>= 0; 0 = "
                       "metadata)", def->gravity_m_s2, def->bearing_v0_m_s, def->probe_mass_kg,
                       def->rope_stiffness_N_m, def->rope_speed_m_s);
    return AD_OK;
}

ad_status dg_rig_resolve(const ad_diag_rig *def, const ad_recording *a, const ad_recording *b,
                         dg_rig *out)
{
    AD_TRY(dg_rig_check(def));
    AD_TRY(rig_value(def->rope_stiffness_N_m, "rope_stiffness_N_m", a, b, 1, &out->k_rope));
    AD_TRY(rig_value(def->rope_speed_m_s, "rope_speed_m_s", a, b, 1, &out->v_rope));
    AD_TRY(rig_value(def->probe_mass_kg, "probe_mass_kg", a, b, 0, &out->mass_kg));
    out->g = def->gravity_m_s2;
    out->v0 = def->bearing_v0_m_s;
    return AD_OK;
}
