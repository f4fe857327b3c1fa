/* Load directions and profiles (the paper's two angles; step, ramp, rope). */
#include <math.h>
#include <string.h>

#include "anchordem/scenario.h"
#include "common/vec3.h"

ad_vec3 ad_load_direction(double h_deg, double v_deg, double leg1_deg)
{
    const double h = (h_deg + leg1_deg) * AD_PI / 180.0, v = v_deg * AD_PI / 180.0;
    return v3(sin(v) * cos(h), sin(v) * sin(h), cos(v));
}

ad_load_def ad_load_def_default(void)
{
    ad_load_def d;
    memset(&d, 0, sizeof d);
    d.profile = AD_LOAD_STEP;
    return d;
}

double ad_load_magnitude_at(const ad_load_def *d, double t)
{
    const double s = t - d->start_s;
    if (s < 0)
        return 0.0;
    switch (d->profile) {
    case AD_LOAD_STEP:
        return d->rise_s > 0 && s < d->rise_s ? d->magnitude_N * s / d->rise_s : d->magnitude_N;
    case AD_LOAD_RAMP: {
        const double f = d->rate_N_s * s;
        return d->magnitude_N > 0 && f > d->magnitude_N ? d->magnitude_N : f;
    }
    case AD_LOAD_ROPE:
        break;
    }
    return 0.0;
}

ad_stop_def ad_stop_def_default(void)
{
    ad_stop_def s;
    memset(&s, 0, sizeof s);
    s.max_time_s = 1.0;
    s.fail_displacement_m = 0.05;
    s.anchor_out_fraction = 0.5;
    s.stable_speed_m_s = 2e-3;
    s.stable_hold_s = 0.1;
    s.stable_after_s = 0.05;
    return s;
}

const char *ad_outcome_name(ad_outcome o)
{
    switch (o) {
    case AD_OUTCOME_STABLE:
        return "stable";
    case AD_OUTCOME_FAILED:
        return "failed";
    case AD_OUTCOME_TIME_LIMIT:
        return "time-limit";
    case AD_OUTCOME_MOVING:
        return "moving";
    }
    return "unknown";
}
