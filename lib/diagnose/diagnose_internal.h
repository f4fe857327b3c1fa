/* Internal: the diagnosis module's shared types (curves as arrays, the state transform, the
 * emulator, the fitter) and the handle. */
#ifndef AD_DIAGNOSE_INTERNAL_H
#define AD_DIAGNOSE_INTERNAL_H

#include <math.h>
#include <stddef.h>

#include "anchordem/diagnose.h"
#include "common/error.h"

#define DG_MAX_CONDITIONS 64
#define DG_MAXP (AD_EFFECT_MAX_PARAMS + 1) /* fitted parameters: s + the effect's */
#define DG_Z95 1.959963984540054          /* two-sided 95 % normal quantile */
#define DG_EMU_MAX_POINTS 2000            /* points of an emulated curve */
#define DG_PAIR_SLOT (AD_EFFECT_COUNT + 1) /* fits[] slot of the forward step's pair */

/* channels, in this order everywhere */
enum { DG_F = 0, DG_X = 1, DG_A1 = 2, DG_A2 = 3, DG_NCH = 4 };
extern const char *const dg_channel_names[DG_NCH];

/* A curve at its own sample times; ch[c] is NULL for an absent channel. */
typedef struct dg_trace {
    size_t n;
    double *t;
    double *ch[DG_NCH];
} dg_trace;
ad_status dg_trace_alloc(dg_trace *tr, size_t n, const int *has);
void dg_trace_free(dg_trace *tr);
/* Copies time_s and the channels present (force_N required). */
ad_status dg_trace_from_recording(const ad_recording *rec, const char *what, dg_trace *tr);
/* Linear interpolation of y(t) at q (clamped to the ends); t increasing. j: a search hint. */
double dg_interp_at(const double *t, const double *y, size_t n, double q, size_t *j);

/* Rig quantities of one condition. */
typedef struct dg_rig {
    double k_rope, v_rope;  /* N/m, m/s */
    double mass_kg, g;      /* probe mass (0 if unknown), gravity */
    double v0;              /* bearing regularisation, m/s */
} dg_rig;
ad_status dg_rig_check(const ad_diag_rig *def); /* ranges of the def's fields */
ad_status dg_rig_resolve(const ad_diag_rig *def, const ad_recording *a, const ad_recording *b,
                         dg_rig *out);

/* Reference quantities of a curve (bounds are relative to them). */
typedef struct dg_ref {
    double peak_N, peak_time_s, peak_x_m, k0_N_m;
} dg_ref;
/* Peak, its time (from the start) and displacement, and initial stiffness (force against
 * displacement, else time, least squares between 10 and 50 % of the peak): dg_features_of. */
void dg_reference(const dg_trace *tr, double onset_frac, dg_ref *out);

/* What the state transform does: the union of every T effect and the strength scale. */
typedef struct dg_tparams {
    double strength;       /* s: the soil law (and the anchor reactions) scaled */
    double rope_factor;    /* k_rope' = factor·k_rope */
    double slack_m;        /* extra slack */
    double compliance_m_N; /* 1/k_a */
    double coulomb, viscous_N_s_m;
    double tilt_N;         /* m g sin(tilt) */
    double gain, offset_N, delay_s;
} dg_tparams;
void dg_tparams_null(dg_tparams *p);
/* Adds effect's parameters theta to p (T effects; R effects leave p alone). AD_ERR_INVALID
 * if the effect needs the probe mass and it is unknown. */
ad_status dg_tparams_set(int effect, const double *theta, const dg_rig *rig, dg_tparams *p);

/* Scratch of the transform (grown on demand). */
typedef struct dg_work {
    size_t cap;
    double *tn, *f, *x, *a1, *a2, *xdot;
} dg_work;
void dg_work_free(dg_work *w);
/* Transforms src and samples it at the grid times tg[0..n): out[c] (NULL to skip) receives
 * channel c. */
ad_status dg_transform(const dg_trace *src, const dg_tparams *p, const dg_rig *rig,
                       const double *tg, size_t n, double *const out[DG_NCH], dg_work *w);

/* The catalogue row of an effect, and the fit range of its parameters. */
typedef struct dg_effect_row {
    const char *name;
    ad_effect_kind kind;
    int np;
    ad_effect_param p[AD_EFFECT_MAX_PARAMS];
    const char *signature, *confound, *discriminator;
} dg_effect_row;
const dg_effect_row *dg_effect(int effect);
/* Whether effect e is evaluated through an emulator in d: an R effect, or a banked effect
 * (the rope) with a bank on some condition. */
int dg_emulated(const struct ad_diagnosis *d, int e);
/* Value of a parameter's reference quantity ("peak_N" → ref->peak_N ...). */
double dg_reference_value(const char *reference, const dg_ref *ref, const dg_rig *rig);

/* Emulator of an R effect over a bank of runs. */
typedef struct dg_emulator dg_emulator;
/* plain 1: the curves are interpolated in the parameter at each time itself (no alignment of
 * their peaks: for a parameter whose runs may change which of several peaks is the highest,
 * as the bond strength does on a small bed). */
ad_status dg_emulator_create(int effect, const dg_trace *base, double null_value,
                             const dg_trace *runs, const double *values, int k, double onset_frac,
                             int plain, dg_emulator **out);
void dg_emulator_destroy(dg_emulator *e);
void dg_emulator_span(const dg_emulator *e, double *lo, double *hi);
/* The emulated curve at p into out (room for DG_EMU_MAX_POINTS points; the channels present in
 * both out and the bank). */
ad_status dg_emulator_eval(const dg_emulator *e, double p, dg_trace *out);
/* The effect id of the bond-strength emulator (the null's re-tuning through DEM runs). */
#define DG_EMU_STRENGTH AD_EFFECT_COUNT
/* Two changes of one baseline b combined to first order: a (an R effect's emulated curve, or
 * a re-run) plus s − b (the strength emulator at s against its value at 1), at a's times
 * (each trace's time from its own first). out has room for a->n points. */
ad_status dg_emulator_combine(const dg_trace *a, const dg_trace *s, const dg_trace *b, dg_trace *out);
/* The emulator's nodes (ascending, the baseline's included): their count, and their values
 * into *p (NULL to skip). */
int dg_emulator_nodes(const dg_emulator *e, const double **p);
/* Leave-one-out of a plain emulator: node j (interior, 1..k−2) predicted from the other nodes
 * by the same interpolation in p (gsl_interp_steffen with >= 3 of them, else linear), and
 * err->ch[c][i] = node j − prediction at the emulator's times err->t (room for
 * DG_EMU_MAX_POINTS points; the channels present in err and the emulator). */
ad_status dg_emulator_loo(const dg_emulator *e, int j, dg_trace *err);

/* ---- noise, features ---- */
/* Whitened, standardised residual: e0 = r0/σ, e_i = (r_i − ρ r_{i−1})/(σ√(1−ρ²)). */
void dg_whiten(const double *r, size_t n, double sigma, double rho, double *e);

/* Features of one curve on a grid, and their standard errors. */
typedef struct dg_features {
    double peak_N, peak_time_s, peak_x_m, k0, onset_s, offset_N, asym;
    double residual_N; /* mean force over the last 10 % of the rows (the plateau) */
    double load_rate;  /* N/s: force against time over 10–50 % of the peak, where k0 is the
                          slope against displacement (NaN without a displacement channel);
                          the mismatch map's, not the acceptance's */
    int has_x, has_asym, has_offset;
} dg_features;
void dg_features_of(const double *t, const double *const ch[DG_NCH], size_t n, double onset_frac,
                    dg_features *out);
struct dg_cond;
/* Standard errors of the features of condition c's recorded curve (noise, seed scatter). */
void dg_feature_sigma(const struct dg_cond *c, double onset_frac, dg_features *sig);
/* The largest |feature(a) − feature(b)| / σ over the features; its name into name. */
double dg_feature_shift(const dg_features *a, const dg_features *b, const dg_features *sig,
                        const char **name);
/* The same over the features the recording rec supports: those whose recorded value is
 * nearer to a's than to b's (rec NULL: every feature, as dg_feature_shift). */
double dg_feature_shift_toward(const dg_features *a, const dg_features *b, const dg_features *rec,
                               const dg_features *sig, const char **name);

/* ---- the handle ---- */
typedef struct dg_phases {
    size_t start[AD_PHASE_COUNT], end[AD_PHASE_COUNT]; /* [start, end) grid indices */
} dg_phases;
void dg_phases_find(const double *f, size_t n, double onset_frac, dg_phases *out);

typedef struct dg_cond {
    char name[64];
    double depth_m;
    int has_depth;
    dg_rig rig;
    dg_trace base;            /* mean simulated curve (at seed 0's times) */
    dg_ref ref;
    int n_seeds;
    double seed_peak_sd_N;    /* scatter of the seeds' peaks */
    size_t n;                 /* grid points */
    double *tg;               /* grid: recorded times */
    double *y[DG_NCH];        /* recorded channels on the grid */
    double *base_g[DG_NCH];   /* baseline on the grid */
    int has[DG_NCH];
    double sigma[DG_NCH], rho[DG_NCH], seed_sigma[DG_NCH];
    /* the emulator's realisation error (docs/diagnosis.md §2), a second AR(1) component of the
       noise, on when emu_on: emu_c[ch][i] the strength bank's leave-one-out squared error per
       unit of the interpolation law, smoothed in time; emu_a[ch][i] the component's sd at the
       strength emu_s_at; emu_rho its lag-1 coefficient; emu_loo_rms the leave-one-out RMS.
       kf_*: the gains of the Kalman whitening filter of the two components (dg_noise_prepare) */
    int emu_on;
    double *emu_c[DG_NCH], *emu_a[DG_NCH];
    double emu_rho[DG_NCH], emu_loo_rms[DG_NCH], emu_s_at, emu_scale;
    double *kf_ku[DG_NCH], *kf_kz[DG_NCH], *kf_is[DG_NCH];
    dg_phases phases;
    dg_features rec_feat;     /* the recorded curve's features (fixed once y is) */
    dg_emulator *emu[AD_EFFECT_COUNT];
    /* the null's re-tuning through DEM: the bond-strength emulator (NULL: a force scale) */
    dg_emulator *emu_s;
    dg_trace emu_s_tr, emu_s_null, emu_mix_tr; /* at s, at 1, an R effect or re-run combined */
    size_t mix_cap;
    int base_rerun;             /* base holds a re-run (ad_diagnosis_rescore) */
    double *null_g[DG_NCH], *final_g[DG_NCH]; /* model curves on the grid after run */
    double *scratch[DG_NCH];  /* model evaluation */
    dg_trace emu_tr;          /* emulator output */
    /* the rope's bank on another cast (ad_diagnosis_add_bank_on): its null B (n = 0: none),
       and T(S), T(B) on the grid (allocated on first use) */
    dg_trace rope_bb;
    double *rope_g[2][DG_NCH];
    dg_work work;
} dg_cond;

/* ---- the noise model of a condition's channel: AR(1) (σ, ρ) plus, when emu_on, the
 * emulator's realisation error a_i z_i, z a unit AR(1) of coefficient emu_rho (noise.c) ---- */
/* The leave-one-out of c's strength bank (c->emu_s) onto the grid: emu_c, emu_rho,
 * emu_loo_rms; emu_on = 1 when the bank has an interior node (a run on each side of it). The
 * amplitude × scale; pool_anchors: the two anchor channels share their mean. */
ad_status dg_emu_noise_setup(dg_cond *c, double scale, int pool_anchors);
/* The term at strength s (emu_a) and the whitening filter; nothing when !emu_on. */
void dg_emu_noise_at(dg_cond *c, double s);
/* The Kalman gains of the two-component model after a change of σ, ρ or emu_a. */
void dg_noise_prepare(dg_cond *c);
/* Marginal variance σ² + a_i², and long-run variance σ²(1+ρ)/(1−ρ) + a_i²(1+ρ_e)/(1−ρ_e), of
 * channel ch at grid point i. */
double dg_noise_var(const dg_cond *c, int ch, size_t i);
double dg_noise_lrv(const dg_cond *c, int ch, size_t i);

/* Whitening of one channel's residual, point by point (no allocation): the AR(1) innovations
 * (r_i − ρ r_{i−1})/(σ√(1−ρ²)) without the emulator term, the standardised Kalman innovations
 * of the two-component model with it. */
typedef struct dg_whitener {
    const double *ku, *kz, *is, *a; /* NULL is: plain AR(1) */
    double sg, rho, si, rho_e;
    double mu, mz, prev;
} dg_whitener;
static inline void dg_whitener_init(const dg_cond *c, int ch, dg_whitener *w)
{
    w->sg = c->sigma[ch];
    w->rho = c->rho[ch];
    w->si = w->sg * sqrt(1.0 - w->rho * w->rho);
    w->rho_e = c->emu_rho[ch];
    w->is = c->emu_on ? c->kf_is[ch] : NULL;
    w->ku = c->kf_ku[ch];
    w->kz = c->kf_kz[ch];
    w->a = c->emu_a[ch];
    w->mu = w->mz = w->prev = 0.0;
}
/* The whitened value of residual r at grid point j (j = 0, 1, ... in order). */
static inline double dg_whitener_step(dg_whitener *w, size_t j, double r)
{
    if (!w->is) {
        const double e = j == 0 ? r / w->sg : (r - w->rho * w->prev) / w->si;
        w->prev = r;
        return e;
    }
    /* predict (u, z) from the last update, innovation, update with the precomputed gains */
    const double pu = j ? w->rho * w->mu : 0.0, pz = j ? w->rho_e * w->mz : 0.0;
    const double nu = r - pu - w->a[j] * pz;
    w->mu = pu + w->ku[j] * nu;
    w->mz = pz + w->kz[j] * nu;
    return nu * w->is[j];
}

/* One fit; fixed_effect (AD_EFFECT_NONE if none) is a first effect held at fixed_theta while
 * effect is fitted on top of it (the forward step). */
typedef struct dg_fit {
    int effect, np, ok;
    double theta[AD_EFFECT_MAX_PARAMS], ci_lo[AD_EFFECT_MAX_PARAMS], ci_hi[AD_EFFECT_MAX_PARAMS];
    double s, s_sd, chi2, max_corr, cond;
    int fixed_effect;
    double fixed_theta[AD_EFFECT_MAX_PARAMS];
} dg_fit;

struct ad_diagnosis {
    ad_errbuf err;
    ad_diagnosis_def def;
    int n_cond;
    dg_cond cond[DG_MAX_CONDITIONS];
    int ran;
    double n_eff;
    /* fit ranges of each effect's parameters (absolute), and their physical bounds */
    double fit_lo[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS], fit_hi[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS];
    double phys_lo[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS], phys_hi[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS];
    double s_lo, s_hi;      /* fit range of the strength s (the strength banks' span with them) */
    int n_cand;
    ad_candidate cand[AD_EFFECT_COUNT + 1];
    dg_fit fits[AD_EFFECT_COUNT + 2]; /* null, candidates, then DG_PAIR_SLOT */
    ad_diagnosis_summary summary;
    ad_mismatch *map;
    size_t map_n, map_cap;
    int rescored;
    ad_rescore rescore;
    int has_pair;           /* the forward step found a second effect */
    dg_fit pair;            /* its fit, the first effect fixed in */
    ad_candidate pair_cand;
};

/* The model of fit m (its effect, parameters, s and fixed first effect) on condition c's grid
 * into out[c]. */
ad_status dg_model_eval(ad_diagnosis *d, dg_cond *c, const dg_fit *m, double *const out[DG_NCH]);
/* Fits effect (AD_EFFECT_NONE: the null) on top of fixed's effect at its parameters (fixed
 * NULL: none) on the conditions with use[i] != 0 (NULL: all), to data[i·DG_NCH + ch] (NULL: the
 * recordings), from `starts` starting points. */
ad_status dg_fit_run(ad_diagnosis *d, int effect, const dg_fit *fixed, const int *use, double *const *data,
                     int starts, dg_fit *out);
/* the same, every start's strength s at s0 (a re-run made at a fitted strength) */
ad_status dg_fit_run_from(ad_diagnosis *d, int effect, const dg_fit *fixed, const int *use, double *const *data,
                          int starts, double s0, dg_fit *out);
/* Fit ranges for the def and the conditions added. */
ad_status dg_ranges(ad_diagnosis *d);
/* The mismatch map and the structure of a residual. */
ad_status dg_map_build(ad_diagnosis *d);
/* Structure of the force residual of model curves g (per condition) fitted at strength s:
 * Ljung–Box p (min over conditions, Bonferroni-corrected) and the largest PELT segment
 * |mean|/σ. With the emulator's term, a condition found structured is read again with the
 * term at s and its amplitude profiled in [0, 1], and is structured only if that reading
 * agrees (*term_kappa: the largest such fraction that cleared a condition, else NaN; may be
 * NULL). The conditions' noise model is left as it was. */
ad_status dg_structure(ad_diagnosis *d, double s, double *const *g, double *lb_p, double *seg_sigma,
                       double *term_kappa);
/* Model curves of a fit on every condition into their null_g (final = 0) or final_g (1). */
ad_status dg_fit_curves(ad_diagnosis *d, const dg_fit *f, int final);
/* the summary names candidate c: its effect, parameters and intervals (select.c) */
void dg_summary_take(ad_diagnosis_summary *s, const ad_candidate *c);
/* the verdict UNEXPLAINED with effect as the partial one: no effect named, no ties, no
   parameters, no advice (select.c) */
void dg_summary_partial(ad_diagnosis_summary *s, int effect);
/* a judge refutes the named effect: dg_summary_partial, and no confirmation, second effect or
   leave-one-out kept (select.c) */
void dg_summary_refuted(ad_diagnosis_summary *s, int effect);
/* The reading at rest (at_rest.c; docs/diagnosis.md §6): the level and trend z of y − ref[i]
 * where ref[i] is at rest about ref_level (and, unless also is NULL, also[i] about also_level
 * too), the worst condition with 8 points into *out (out->checked 0: none); the level's
 * variance adds off_sd². The sensor's fitted offset where the summary names it (first or
 * second), else 0; the final curves judged so (the sensor's offset sd added where named). */
ad_status dg_at_rest(ad_diagnosis *d, double *const *ref, double ref_level, double *const *also,
                     double also_level, double off_sd, ad_at_rest *out);
double dg_sensor_offset(const ad_diagnosis_summary *s);
ad_status dg_final_at_rest(ad_diagnosis *d, ad_at_rest *out);
/* leave one condition out with effect (select.c): fills s->loco_* */
ad_status dg_loco(ad_diagnosis *d, int effect, ad_diagnosis_summary *s);
/* The candidate record of a fit (BIC with d->n_eff, CI test, identifiability). */
void dg_candidate_fill(ad_diagnosis *d, const dg_fit *f, ad_candidate *c);
/* Feature shift of fit f against the null curves (or the final curves), and its force RMS,
 * into cand. */
ad_status dg_candidate_features(ad_diagnosis *d, const dg_fit *f, int against_final, ad_candidate *cand);
/* Whether effect e can be fitted with these conditions and this def. */
int dg_eligible(const ad_diagnosis *d, int e);
/* Selection: bootstrap threshold, acceptance and verdict. */
ad_status dg_select(ad_diagnosis *d);
double dg_rms(const double *a, const double *b, size_t lo, size_t hi);

#endif
