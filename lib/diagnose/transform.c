/* The T effects as one exact transform of a baseline curve (docs/diagnosis.md §3).
 *
 * The baseline is read as a sequence of quasi-static states j: rope tension F_j, probe
 * displacement x_j, anchor reactions, reached at time t_j. The rope equation
 * k_r (v t − slack − x) = F (the far end moves at v from t = 0) holds in every state, so
 * v t_j = s_b + x_j + F_j/k_r with the baseline's own slack s_b. A T effect changes the law
 * a state stands for (tension F'_j, measured displacement x'_j) and the rope (k'_r, extra
 * slack Δs); the same state is then reached when v t'_j = s_b + Δs + x'_j + F'_j/k'_r, i.e.
 *     t'_j = t_j + (Δs + (x'_j − x_j) + F'_j/k'_r − F_j/k_r) / v,
 * which needs neither s_b nor a smooth law. Forward in time the probe follows the states in
 * order; where t'_j runs backwards (a softening branch steeper than the rope, Fairhurst &
 * Hudson 1999 "class II") the branch has ended and the probe jumps to the next state that
 * is reached later — a snap. Sampling at time q therefore takes the first state whose running
 * maximum of t'_j reaches q. Past the last state every channel holds its last value.
 * Per effect (sources and reasoning):
 *   strength s:   F' = s F, anchors s·a (the soil law scaled; the calibration's uncertainty)
 *   rope:         k'_r = f k_r, Δs = slack (series springs: 1/k = 1/k_soil + 1/k_r)
 *   anchor joint: x' = x + C·s(a1 + a2), the anchors' reactions (a series spring at the
 *                 anchor joints: the probe's displacement includes their deflection; the rope
 *                 equation then sees the softened law); C·sF without the anchor channels
 *   bearing:      F' += μ N tanh(ẋ/v0) + c ẋ, N = m g (regularised Coulomb, as
 *                 ad_bearing_friction; the probe's speed ẋ from displacement_m, else from
 *                 the rope kinematics ẋ = v − Ḟ/k_r, in the transformed timing by fixed-point
 *                 iteration), in the states where the rope is taut (F > 0): a slack rope
 *                 carries nothing, the friction slows the probe's flight instead
 *   tilt:         F' += m g sin(tilt) in the states where the rope is taut, F > 0 after the
 *                 first contact (the probe is pressed toward the wall; once the rope is taut
 *                 it carries that weight too; before, the wall does, so nothing is seen —
 *                 unlike a sensor offset; in a flight the weight slows the probe instead).
 *                 The rope takes the step up while the probe is held: a linear ramp in time.
 *                 The soil's preload shift W/k0 of the displacement is neglected.
 *   sensor:       F_meas = g F + F0 (applied last, force channel only)
 *   delay:        F_meas(t) = F(t − τ) (force channel only; a sensor or acquisition lag). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/vec3.h"
#include "diagnose/diagnose_internal.h"

void dg_tparams_null(dg_tparams *p)
{
    *p = (dg_tparams){.strength = 1.0, .rope_factor = 1.0, .gain = 1.0};
}

ad_status dg_tparams_set(int effect, const double *th, const dg_rig *rig, dg_tparams *p)
{
    const double W = rig->mass_kg * rig->g;
    switch (effect) {
    case AD_EFFECT_SENSOR:
        p->offset_N = th[0];
        p->gain = th[1];
        break;
    case AD_EFFECT_DELAY:
        p->delay_s = th[0];
        break;
    case AD_EFFECT_ROPE:
        p->rope_factor = th[0];
        p->slack_m = th[1];
        break;
    case AD_EFFECT_ANCHOR_COMPLIANCE:
        p->compliance_m_N = th[0];
        break;
    case AD_EFFECT_BEARING:
    case AD_EFFECT_TILT:
        if (!(rig->mass_kg > 0))
            return ad_fail(NULL, AD_ERR_INVALID,
                           "diagnosis: effect %s needs the probe mass: set ad_diag_rig.probe_mass_kg "
                           "(> 0) or the probe_mass_kg metadata", ad_effect_name(effect));
        if (effect == AD_EFFECT_BEARING) {
            p->coulomb = th[0] * W;
            p->viscous_N_s_m = th[1];
        } else {
            p->tilt_N = W * sin(th[0] * AD_PI / 180.0);
        }
        break;
    default:
        break;
    }
    return AD_OK;
}

void dg_work_free(dg_work *w)
{
    free(w->tn);
    free(w->f);
    free(w->x);
    free(w->a1);
    free(w->a2);
    free(w->xdot);
    memset(w, 0, sizeof *w);
}

static ad_status work_reserve(dg_work *w, size_t m)
{
    if (w->cap >= m)
        return AD_OK;
    dg_work_free(w);
    w->tn = malloc(m * sizeof *w->tn);
    w->f = malloc(m * sizeof *w->f);
    w->x = malloc(m * sizeof *w->x);
    w->a1 = malloc(m * sizeof *w->a1);
    w->a2 = malloc(m * sizeof *w->a2);
    w->xdot = malloc(m * sizeof *w->xdot);
    if (!w->tn || !w->f || !w->x || !w->a1 || !w->a2 || !w->xdot) {
        dg_work_free(w);
        return ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory for %zu states", m);
    }
    w->cap = m;
    return AD_OK;
}

/* Samples the states (times tn[0..m), channels ys[k]) at q_i = tg[i] − shift by the forward
 * branch rule (first state whose running maximum of tn reaches q). */
static void sample(const double *tn, size_t m, const double *const *ys, double *const *outs, int ny,
                   const double *tg, size_t n, double shift)
{
    size_t j = 0;
    double env = tn[0];
    for (size_t i = 0; i < n; i++) {
        const double q = tg[i] - shift;
        while (j < m && env < q) {
            j++;
            if (j < m && tn[j] > env)
                env = tn[j];
        }
        for (int k = 0; k < ny; k++) {
            double v;
            if (j == 0)
                v = ys[k][0];
            else if (j >= m)
                v = ys[k][m - 1];
            else {
                const double den = tn[j] - tn[j - 1];
                double w = den > 0 ? (q - tn[j - 1]) / den : 1.0;
                w = w < 0 ? 0 : w > 1 ? 1 : w;
                v = ys[k][j - 1] + w * (ys[k][j] - ys[k][j - 1]);
            }
            outs[k][i] = v;
        }
    }
}

/* The probe's flights after a pull-out (states after the first contact where the rope is
 * slack): no rope equation holds there, the probe flies ahead of the rope on its own. It
 * leaves when its last taut state is reached, so each flight state keeps that state's
 * shift of time, and the bearing's friction and the tilt's weight, which the rope no longer
 * carries, slow it: Δv' = −(μN tanh(u/v0) + c u + m g sin(tilt))/m at the speed
 * u = ẋ_b + Δv ≥ 0 (friction stops the probe, it does not pull it back), integrated over the
 * baseline's states (semi-implicit Euler), x' = x + Δx. A flight slowed enough for the rope
 * to catch up would be taut again: the baseline has no such state, so that is not modelled
 * (at test scale the probe leaves at twice the rope's speed and loses a tenth of it). */
static void flights(const double *tb, const double *fb, const double *xb, size_t j_taut, size_t m,
                    const dg_tparams *p, const dg_rig *rig, dg_work *w)
{
    size_t last = j_taut;
    double dv = 0, dxf = 0;
    for (size_t j = j_taut; j < m; j++) {
        if (fb[j] > 0) {
            last = j;
            dv = dxf = 0;
            continue;
        }
        const double h = tb[j] - tb[j - 1];
        const double ub = h > 0 ? (xb[j] - xb[j - 1]) / h : 0.0;
        double u = ub + dv;
        if (u > 0) {
            const double a = (p->coulomb * tanh(u / rig->v0) + p->viscous_N_s_m * u + p->tilt_N) / rig->mass_kg;
            dv -= a * h;
            if (ub + dv < 0)
                dv = -ub;
        }
        dxf += dv * h;
        w->x[j] += dxf;
        w->tn[j] = tb[j] + (w->tn[last] - tb[last]);
    }
}

ad_status dg_transform(const dg_trace *src, const dg_tparams *p, const dg_rig *rig,
                       const double *tg, size_t n, double *const out[DG_NCH], dg_work *w)
{
    const size_t m = src->n;
    AD_TRY(work_reserve(w, m));
    const double *tb = src->t, *fb = src->ch[DG_F], *xb = src->ch[DG_X];
    const double kr = rig->k_rope, kn = p->rope_factor * rig->k_rope, v = rig->v_rope;
    /* the states' new times; with the bearing the probe's speed depends on them, so the
     * speed is taken from the transformed timing by a fixed-point iteration (3 passes;
     * the first from the baseline's timing) */
    const int bearing = p->coulomb != 0.0 || p->viscous_N_s_m != 0.0;
    /* the last slack state (zero tension) stands for the probe at rest until the rope went
     * taut: give it the taut moment from the rope equation of the first taut state, so that
     * the rise between the two starts where it did, not a sample early */
    size_t j_slack = m, j_taut = m;
    double t_taut = 0;
    for (size_t j = 0; j < m; j++)
        if (fb[j] > 0) {
            j_taut = j;
            if (j > 0 && fb[j - 1] <= 0) {
                t_taut = tb[j] - ((xb ? xb[j] - xb[j - 1] : 0.0) + fb[j] / kr) / v;
                if (t_taut > tb[j - 1] && t_taut < tb[j])
                    j_slack = j - 1;
            }
            break;
        }
    for (int pass = 0; pass < (bearing ? 4 : 1); pass++) {
        if (bearing)
            for (size_t j = 0; j < m; j++) {
                /* central differences, except at rest: a state reached without moving from
                 * the one before has no speed (static friction holds the probe) */
                const size_t a = j > 0 ? j - 1 : 0, b = j + 1 < m && !(xb && xb[j] == xb[a]) ? j + 1 : j;
                double dt = pass ? w->tn[b] - w->tn[a] : 0.0;
                if (!(dt > 0))
                    dt = tb[b] - tb[a];
                if (!(dt > 0))
                    w->xdot[j] = 0.0;
                else if (xb)
                    w->xdot[j] = (pass ? w->x[b] - w->x[a] : xb[b] - xb[a]) / dt;
                else
                    w->xdot[j] = v - (fb[b] - fb[a]) / (kr * dt);
            }
        for (size_t j = 0; j < m; j++) {
            const double fs = p->strength * fb[j];
            double f = fs;
            /* the bearing's friction and the tilt's weight reach the rope only where it is
               taut: after a pull-out the probe flies ahead of a slack rope (at test scale at
               twice the rope's speed) and the friction slows the flight; the rope carries
               nothing. Until 2026-12-24 both were added in those states too: a Coulomb
               bearing of 0.295 m g showed 3.2 N on a slack rope where the DEM run with it
               has none (docs/diagnosis.md §13) */
            const int taut = j >= j_taut && fb[j] > 0;
            if (bearing && taut)
                f += p->coulomb * tanh(w->xdot[j] / rig->v0) + p->viscous_N_s_m * w->xdot[j];
            if (taut)
                f += p->tilt_N;
            /* the joints deflect under the anchors' reactions, where the baseline has them:
               the soil holds the legs as well, and early in a pull it carries the rope's
               force with the anchors unloaded (test scale: 35 N, the anchors 0.1 N) */
            const double fa = src->ch[DG_A1] && src->ch[DG_A2] ? p->strength * (src->ch[DG_A1][j] + src->ch[DG_A2][j]) : fs;
            const double dx = p->compliance_m_N * fa;
            w->f[j] = f;
            w->x[j] = (xb ? xb[j] : 0.0) + dx;
            w->tn[j] = (j == j_slack ? t_taut : tb[j]) + (p->slack_m + dx + f / kn - fb[j] / kr) / v;
        }
        if ((bearing || p->tilt_N != 0.0) && xb && rig->mass_kg > 0)
            flights(tb, fb, xb, j_taut, m, p, rig, w);
    }
    for (size_t j = 0; j < m; j++) {
        w->a1[j] = src->ch[DG_A1] ? p->strength * src->ch[DG_A1][j] : 0.0;
        w->a2[j] = src->ch[DG_A2] ? p->strength * src->ch[DG_A2][j] : 0.0;
    }
    /* force (delayed), then the other channels */
    if (out[DG_F]) {
        const double *ys[1] = {w->f};
        double *os[1] = {out[DG_F]};
        sample(w->tn, m, ys, os, 1, tg, n, p->delay_s);
        for (size_t i = 0; i < n; i++)
            out[DG_F][i] = p->gain * out[DG_F][i] + p->offset_N;
    }
    const double *ys[3];
    double *os[3];
    int ny = 0;
    const double *srcs[3] = {w->x, w->a1, w->a2};
    for (int c = DG_X; c < DG_NCH; c++)
        if (out[c] && (c != DG_X || xb || p->compliance_m_N != 0.0) &&
            (c == DG_X || src->ch[c])) {
            ys[ny] = srcs[c - DG_X];
            os[ny++] = out[c];
        }
    if (ny)
        sample(w->tn, m, ys, os, ny, tg, n, 0.0);
    return AD_OK;
}
