/* One loading trial: copy the prepared bed and probe, apply the load at the probe body's
 * centre of mass through the probe's load function, step, sample the recorders and apply
 * the stop rules (docs/scenario.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/bond.h"
#include "anchordem/record.h"
#include "common/error.h"
#include "common/vec3.h"
#include "probe/probe_internal.h"
#include "common/quat.h"
#include "scenario/scenario_internal.h"

ad_scenario_def ad_scenario_def_default(void)
{
    ad_scenario_def d;
    memset(&d, 0, sizeof d);
    d.load = ad_load_def_default();
    d.stop = ad_stop_def_default();
    d.gravity_m_s2 = v3(0, 0, -9.81e-4);
    d.sample_interval_s = 1e-3;
    d.snapshot_prefix = "trial";
    d.bearing_regularisation_m_s = 1e-4;
    d.bearing_normal = v3(0, 1, 0);
    return d;
}

static ad_status check_def(const ad_scenario_def *d)
{
#define REQ(cond, ...)                                                                        \
    do {                                                                                      \
        if (!(cond))                                                                          \
            return ad_fail(NULL, AD_ERR_INVALID, __VA_ARGS__);                                \
    } while (0)
    const ad_load_def *l = &d->load;
    REQ(l->profile >= AD_LOAD_STEP && l->profile <= AD_LOAD_ROPE,
        "scenario: load.profile = %d; must be 0 (step), 1 (ramp) or 2 (rope)", (int)l->profile);
    REQ(isfinite(l->horizontal_deg), "scenario: load.horizontal_deg must be finite");
    REQ(l->vertical_deg >= 0 && l->vertical_deg <= 180,
        "scenario: load.vertical_deg = %g; must be in [0, 180]", l->vertical_deg);
    REQ(l->start_s >= 0 && isfinite(l->start_s), "scenario: load.start_s = %g; must be >= 0", l->start_s);
    if (l->profile == AD_LOAD_STEP) {
        REQ(l->magnitude_N >= 0 && isfinite(l->magnitude_N),
            "scenario: load.magnitude_N = %g; must be >= 0", l->magnitude_N);
        REQ(l->rise_s >= 0 && isfinite(l->rise_s), "scenario: load.rise_s = %g; must be >= 0", l->rise_s);
    } else if (l->profile == AD_LOAD_RAMP) {
        REQ(l->rate_N_s > 0 && isfinite(l->rate_N_s), "scenario: load.rate_N_s = %g; must be > 0",
            l->rate_N_s);
        REQ(l->magnitude_N >= 0, "scenario: load.magnitude_N = %g; must be >= 0 (0: no cap)",
            l->magnitude_N);
    } else {
        REQ(l->rope_stiffness_N_m > 0 && isfinite(l->rope_stiffness_N_m),
            "scenario: load.rope_stiffness_N_m = %g; must be > 0", l->rope_stiffness_N_m);
        REQ(l->rope_speed_m_s > 0 && isfinite(l->rope_speed_m_s),
            "scenario: load.rope_speed_m_s = %g; must be > 0", l->rope_speed_m_s);
        REQ(v3_isfinite(l->rope_attach_m), "scenario: load.rope_attach_m must be finite");
        REQ(l->rope_slack_m >= 0 && isfinite(l->rope_slack_m),
            "scenario: load.rope_slack_m = %g; must be >= 0", l->rope_slack_m);
    }
    const ad_stop_def *s = &d->stop;
    REQ(s->max_time_s > 0 && isfinite(s->max_time_s), "scenario: stop.max_time_s = %g; must be > 0",
        s->max_time_s);
    REQ(s->fail_displacement_m > 0, "scenario: stop.fail_displacement_m = %g; must be > 0",
        s->fail_displacement_m);
    REQ(s->fail_anchors_out >= 0 && s->fail_anchors_out <= AD_MAX_LEGS,
        "scenario: stop.fail_anchors_out = %d; must be in 0..%d", s->fail_anchors_out, AD_MAX_LEGS);
    REQ(s->anchor_out_fraction > 0 && s->anchor_out_fraction <= 2,
        "scenario: stop.anchor_out_fraction = %g; must be in (0, 2]", s->anchor_out_fraction);
    REQ(s->stable_speed_m_s > 0 && s->stable_hold_s > 0 && s->stable_after_s >= 0,
        "scenario: stop.stable_speed_m_s and stable_hold_s must be > 0, stable_after_s >= 0");
    REQ(v3_isfinite(d->gravity_m_s2), "scenario: gravity_m_s2 must be finite");
    REQ(!d->probe_gravity_own || v3_isfinite(d->probe_gravity_m_s2),
        "scenario: probe_gravity_m_s2 must be finite");
    REQ(d->bearing_coulomb >= 0 && isfinite(d->bearing_coulomb) && d->bearing_viscous_N_s_m >= 0 &&
            isfinite(d->bearing_viscous_N_s_m),
        "scenario: bearing_coulomb = %g and bearing_viscous_N_s_m = %g; must be >= 0",
        d->bearing_coulomb, d->bearing_viscous_N_s_m);
    REQ(!(d->bearing_coulomb > 0) || (d->bearing_regularisation_m_s > 0 && v3_norm(d->bearing_normal) > 0),
        "scenario: bearing_regularisation_m_s = %g must be > 0 and bearing_normal non-zero",
        d->bearing_regularisation_m_s);
    REQ(d->sample_interval_s > 0 && isfinite(d->sample_interval_s),
        "scenario: sample_interval_s = %g; must be > 0", d->sample_interval_s);
    REQ(d->n_snapshots >= 0 && d->n_snapshots <= 16, "scenario: n_snapshots = %d; must be in 0..16",
        d->n_snapshots);
    REQ(d->threads >= 0, "scenario: threads = %d; must be >= 0", d->threads);
#undef REQ
    return AD_OK;
}

typedef struct load_ctx {
    const ad_load_def *load;
    const ad_scenario_def *def;
    double body_mass;   /* the probe's mass: the bearing friction's normal load */
    ad_vec3 dir;
    int body;
    double t0;          /* bed time when the trial started */
    ad_vec3 attach0;    /* rope attachment point at the start, world */
    double tension;     /* current rope tension */
} load_ctx;

static ad_vec3 attach_point(const ad_probe *p, int body, ad_vec3 off)
{
    ad_vec3 com;
    ad_quat q;
    ad_probe_body_pose(p, body, &com, &q);
    return v3_add(com, quat_rotate(q, off));
}

ad_vec3 ad_bearing_friction(ad_vec3 vel, ad_vec3 normal, double N, double mu, double c, double v0)
{
    const ad_vec3 n = v3_unit(normal);
    const ad_vec3 v = v3_sub(vel, v3_scale(n, v3_dot(vel, n)));
    const double speed = v3_norm(v);
    if (!(speed > 0) || !(v0 > 0))
        return v3(0, 0, 0);
    /* Coulomb regularised by tanh(|v|/v₀) (no chatter at rest), plus viscous */
    const double mag = mu * N * tanh(speed / v0) + c * speed;
    return v3_scale(v, -mag / speed);
}

/* Air-bearing friction on the body (ad_scenario_def.bearing_*); the bearings carry the
 * probe's weight component along their normal. */
static ad_vec3 bearing_force(const load_ctx *c, const ad_probe *p)
{
    const ad_scenario_def *d = c->def;
    if (!(d->bearing_coulomb > 0) && !(d->bearing_viscous_N_s_m > 0))
        return v3(0, 0, 0);
    ad_body_state s;
    ad_probe_body_state(p, c->body, &s);
    const ad_vec3 g = d->probe_gravity_own ? d->probe_gravity_m_s2 : d->gravity_m_s2;
    const double N = c->body_mass * fabs(v3_dot(g, v3_unit(d->bearing_normal)));
    return ad_bearing_friction(s.velocity_m_s, d->bearing_normal, N, d->bearing_coulomb,
                               d->bearing_viscous_N_s_m, d->bearing_regularisation_m_s);
}

static ad_status apply_load(ad_probe *p, double time, void *user)
{
    load_ctx *c = user;
    const double t = time - c->t0;
    const ad_vec3 fb = bearing_force(c, p);
    if (c->load->profile != AD_LOAD_ROPE)
        return ad_probe_set_body_load(
            p, c->body, v3_add(v3_scale(c->dir, ad_load_magnitude_at(c->load, t)), fb), v3(0, 0, 0));
    /* rope: far end at attach0 + d·v·(t − start); tension = k·max(0, stretch − slack) along d */
    const double s = t - c->load->start_s;
    const ad_vec3 a = attach_point(p, c->body, c->load->rope_attach_m);
    const double pulled = s > 0 ? c->load->rope_speed_m_s * s : 0.0;
    const double stretch = pulled - v3_dot(v3_sub(a, c->attach0), c->dir) - c->load->rope_slack_m;
    c->tension = stretch > 0 ? c->load->rope_stiffness_N_m * stretch : 0.0;
    const ad_vec3 f = v3_scale(c->dir, c->tension);
    ad_vec3 com;
    ad_quat q;
    ad_probe_body_pose(p, c->body, &com, &q);
    return ad_probe_set_body_load(p, c->body, v3_add(f, fb), v3_cross(v3_sub(a, com), f));
}

/* Column layout of the trace. */
enum {
    C_T, C_LX, C_LY, C_LZ, C_FX, C_FY, C_FZ, C_F, C_VX, C_VY, C_VZ, C_V, C_DX, C_DY, C_DZ, C_D,
    C_ROT, C_BONDS, C_OUT, C_ROPE, C_ANCHOR /* then 3 per anchor, then 3 per footpad */
};

static int build_columns(int legs, const char **names, char buf[][40])
{
    static const char *fixed[] = {"time_s", "load_x_N", "load_y_N", "load_z_N", "force_x_N",
                                  "force_y_N", "force_z_N", "force_N", "velocity_x_m_s",
                                  "velocity_y_m_s", "velocity_z_m_s", "speed_m_s",
                                  "displacement_x_m", "displacement_y_m", "displacement_z_m",
                                  "displacement_m", "rotation_rad", "bonds_broken", "anchors_out",
                                  "rope_tension_N"};
    int n = 0;
    for (; n < C_ANCHOR; n++)
        names[n] = fixed[n];
    const char ax[3] = {'x', 'y', 'z'};
    for (int k = 0; k < legs; k++)
        for (int c = 0; c < 3; c++) {
            snprintf(buf[n], 40, "anchor%d_%c_N", k + 1, ax[c]);
            names[n] = buf[n];
            n++;
        }
    for (int k = 0; k < legs; k++)
        for (int c = 0; c < 3; c++) {
            snprintf(buf[n], 40, "footpad%d_%c_N", k + 1, ax[c]);
            names[n] = buf[n];
            n++;
        }
    return n;
}

static size_t broken_count(const ad_bed *b)
{
    ad_bond_counts bc;
    if (ad_bed_bond_counts(b, &bc) != AD_OK)
        return 0;
    return bc.broken_tension + bc.broken_shear;
}

static ad_status snapshot(const ad_scenario_def *d, ad_bed *b, const char *tag)
{
    if (!d->snapshot_dir)
        return AD_OK;
    char path[1024];
    snprintf(path, sizeof path, "%s/%s_%s.vtu", d->snapshot_dir,
             d->snapshot_prefix ? d->snapshot_prefix : "trial", tag);
    ad_particle_view v;
    AD_TRY(ad_bed_view(b, &v));
    return ad_vtk_write_particles(path, &v);
}

ad_status ad_scenario_run(const ad_scenario_def *d, const ad_bed *bed0, const ad_probe *probe0,
                          ad_scenario_result *res)
{
    if (!d || !bed0 || !probe0 || !res)
        return ad_fail(NULL, AD_ERR_NULL, "ad_scenario_run: NULL argument");
    memset(res, 0, sizeof *res);
    AD_TRY(check_def(d));
    ad_probe_parts pt;
    AD_TRY(ad_probe_parts_get(probe0, &pt));
    if (ad_probe_bed(probe0) != bed0)
        return ad_fail(NULL, AD_ERR_STATE, "scenario: the probe is not attached to this bed");
    ad_bed *b = NULL;
    ad_probe *p = NULL;
    ad_trace *tr = NULL;
    ad_vec3 *ring = NULL; /* the drift window, below */
    AD_TRY(ad_probe_clone_attached(probe0, &b, &p));
    ad_status st = ad_bed_set_gravity(b, d->gravity_m_s2);
    if (st == AD_OK)
        st = ad_probe_set_gravity(p, d->probe_gravity_own ? d->probe_gravity_m_s2 : d->gravity_m_s2);
    if (st == AD_OK)
        st = ad_probe_set_held(p, 0); /* a prepared probe may be held in place: release it */
    if (st == AD_OK && d->threads > 0)
        st = ad_bed_set_threads(b, d->threads);
    const char *names[AD_TRACE_MAX_COLUMNS];
    char buf[AD_TRACE_MAX_COLUMNS][40];
    const int ncol = build_columns(pt.legs, names, buf);
    if (st == AD_OK && d->record_trace)
        st = ad_trace_create(names, ncol, &tr);
    if (st != AD_OK)
        goto done;

    load_ctx lc = {&d->load, d, 0.0, ad_load_direction(d->load.horizontal_deg, d->load.vertical_deg, 0.0),
                   pt.body, ad_bed_time(b), v3(0, 0, 0), 0.0};
    {
        ad_vec3 com; /* the bearings carry the whole probe */
        ad_probe_mass_centre(p, &lc.body_mass, &com);
    }
    {
        /* the angles count from leg 1 */
        const double az1 = atan2(pt.leg_direction[0].y, pt.leg_direction[0].x) * 180.0 / AD_PI;
        lc.dir = ad_load_direction(d->load.horizontal_deg, d->load.vertical_deg, az1);
    }
    lc.attach0 = attach_point(p, pt.body, d->load.rope_attach_m);
    if ((st = ad_probe_set_load_fn(p, apply_load, &lc)) != AD_OK)
        goto done;

    ad_body_state s0;
    ad_probe_body_state(p, pt.body, &s0);
    ad_vec3 tip0[AD_MAX_LEGS];
    for (int k = 0; k < pt.legs; k++)
        tip0[k] = attach_point(p, pt.anchor_body[k], pt.anchor_tip_body_m[k]);
    const size_t broken0 = broken_count(b);
    const double dt = ad_bed_time_step(b);
    long chunk = (long)floor(d->sample_interval_s / dt + 0.5);
    if (chunk < 1)
        chunk = 1;
    const int fail_out = d->stop.fail_anchors_out > 0 ? d->stop.fail_anchors_out : pt.legs;
    double load_full = d->load.start_s + d->load.rise_s;
    if (d->load.profile == AD_LOAD_RAMP)
        load_full = d->load.magnitude_N > 0 ? d->load.start_s + d->load.magnitude_N / d->load.rate_N_s
                                            : INFINITY;
    if (d->load.profile == AD_LOAD_ROPE)
        load_full = INFINITY; /* a rope keeps pulling: no stability stop */
    res->outcome = AD_OUTCOME_TIME_LIMIT;
    res->failure_time_s = NAN;
    for (int k = 0; k < AD_MAX_LEGS; k++) {
        res->anchor_out_time_s[k] = NAN;
        res->pullout_order[k] = -1;
    }
    double slow_since = NAN;
    /* the centre of mass at the last samples, for the mean speed over the last stable_hold_s
       (a ring of `win` + 1 samples; allocated once, before the loop) */
    const double sample_dt = (double)chunk * dt;
    const double hold = fmin(d->stop.stable_hold_s, d->stop.max_time_s + sample_dt);
    const long win = (long)ceil(hold / sample_dt - 1e-9);
    ring = malloc((size_t)(win + 1) * sizeof *ring);
    long n_samples = 0;
    if (!ring) {
        st = ad_fail(NULL, AD_ERR_NOMEM, "scenario: no memory for the drift window (%ld samples)", win + 1);
        goto done;
    }
    res->end_drift_speed_m_s = NAN;
    int snap_done[16] = {0};
    double t = 0.0;
    while (t < d->stop.max_time_s - 0.5 * dt) {
        for (int i = 0; i < d->n_snapshots; i++)
            if (!snap_done[i] && t >= d->snapshot_times_s[i] - 0.5 * dt) {
                char tag[64];
                snprintf(tag, sizeof tag, "t%.4f", d->snapshot_times_s[i]);
                if ((st = snapshot(d, b, tag)) != AD_OK)
                    goto done;
                snap_done[i] = 1;
            }
        if ((st = ad_bed_step(b, chunk)) != AD_OK) {
            st = ad_fail(NULL, st, "scenario: %s", ad_bed_errmsg(b));
            goto done;
        }
        t = ad_bed_time(b) - lc.t0;
        /* sample */
        ad_body_state s;
        ad_probe_body_state(p, pt.body, &s);
        ad_vec3 ftot = v3(0, 0, 0), fa[AD_MAX_LEGS], ff[AD_MAX_LEGS], fb;
        for (int k = 0; k < pt.legs; k++) {
            ad_probe_shape_load(p, pt.anchor_shape[k], &fa[k], NULL);
            ad_probe_shape_load(p, pt.footpad_shape[k], &ff[k], NULL);
            ftot = v3_add(ftot, v3_add(fa[k], ff[k]));
        }
        ad_probe_shape_load(p, pt.body_shape, &fb, NULL);
        ftot = v3_add(ftot, fb);
        const double fmag = v3_norm(ftot);
        if (fmag > res->peak_anchoring_force_N) {
            res->peak_anchoring_force_N = fmag;
            res->peak_time_s = t;
        }
        const ad_vec3 disp = v3_sub(s.position_m, s0.position_m);
        const double dmag = v3_norm(disp), speed = v3_norm(s.velocity_m_s);
        ring[n_samples % (win + 1)] = s.position_m;
        n_samples++;
        if (n_samples > win) /* the sample win steps back is still in the ring */
            res->end_drift_speed_m_s =
                v3_norm(v3_sub(s.position_m, ring[(n_samples - 1 - win) % (win + 1)])) / ((double)win * sample_dt);
        res->max_displacement_m = fmax(res->max_displacement_m, dmag);
        res->bonds_broken = broken_count(b) - broken0;
        res->peak_rope_tension_N = fmax(res->peak_rope_tension_N, lc.tension);
        for (int k = 0; k < pt.legs; k++) {
            if (!isnan(res->anchor_out_time_s[k]))
                continue;
            const ad_vec3 tip = attach_point(p, pt.anchor_body[k], pt.anchor_tip_body_m[k]);
            if (v3_norm(v3_sub(tip, tip0[k])) >= d->stop.anchor_out_fraction * pt.anchor_depth_m) {
                res->anchor_out_time_s[k] = t;
                res->pullout_order[res->anchors_out++] = k;
                if (d->snapshot_events) {
                    char tag[64];
                    snprintf(tag, sizeof tag, "anchor%d_out", k + 1);
                    if ((st = snapshot(d, b, tag)) != AD_OK)
                        goto done;
                }
            }
        }
        const ad_vec3 lv = d->load.profile == AD_LOAD_ROPE
                               ? v3_scale(lc.dir, lc.tension)
                               : v3_scale(lc.dir, ad_load_magnitude_at(&d->load, t));
        if (tr) {
            double row[AD_TRACE_MAX_COLUMNS];
            const double r0[C_ANCHOR] = {t, lv.x, lv.y, lv.z, ftot.x, ftot.y, ftot.z, fmag,
                                         s.velocity_m_s.x, s.velocity_m_s.y, s.velocity_m_s.z,
                                         speed, disp.x, disp.y, disp.z, dmag,
                                         quat_angle(quat_mul(s.orientation, quat_conj(s0.orientation))),
                                         (double)res->bonds_broken, (double)res->anchors_out,
                                         lc.tension};
            memcpy(row, r0, sizeof r0);
            int c = C_ANCHOR;
            for (int k = 0; k < pt.legs; k++) {
                row[c++] = fa[k].x;
                row[c++] = fa[k].y;
                row[c++] = fa[k].z;
            }
            for (int k = 0; k < pt.legs; k++) {
                row[c++] = ff[k].x;
                row[c++] = ff[k].y;
                row[c++] = ff[k].z;
            }
            if ((st = ad_trace_append(tr, row)) != AD_OK)
                goto done;
        }
        /* stop rules */
        if (res->anchors_out >= fail_out || dmag > d->stop.fail_displacement_m) {
            res->outcome = AD_OUTCOME_FAILED;
            res->failure_time_s = t;
            break;
        }
        if (t >= load_full + d->stop.stable_after_s && speed < d->stop.stable_speed_m_s) {
            if (isnan(slow_since))
                slow_since = t;
            if (t - slow_since >= d->stop.stable_hold_s - 0.5 * dt) {
                res->outcome = AD_OUTCOME_STABLE;
                break;
            }
        } else
            slow_since = NAN;
        if (d->progress && d->progress(t / d->stop.max_time_s, "trial", d->user)) {
            st = ad_fail(NULL, AD_ERR_CANCELLED, "scenario: cancelled at t = %g s", t);
            goto done;
        }
    }
    res->end_time_s = t;
    /* a trial shorter than the hold: its mean speed over the whole trial */
    if (isnan(res->end_drift_speed_m_s) && n_samples > 0 && t > 0)
        res->end_drift_speed_m_s = v3_norm(v3_sub(ring[(n_samples - 1) % (win + 1)], s0.position_m)) / t;
    /* the time limit: at rest, or still moving (creeping or running away)? */
    if (res->outcome == AD_OUTCOME_TIME_LIMIT && !(res->end_drift_speed_m_s <= d->stop.stable_speed_m_s))
        res->outcome = AD_OUTCOME_MOVING;
    if (d->snapshot_events)
        st = snapshot(d, b, "end");
    if (st == AD_OK && d->on_end)
        st = d->on_end(b, p, res, d->on_end_user);
done:
    if (st == AD_OK) {
        res->trace = tr;
        tr = NULL;
    }
    ad_trace_destroy(tr);
    free(ring);
    ad_probe_destroy(p);
    ad_bed_destroy(b);
    return st;
}
