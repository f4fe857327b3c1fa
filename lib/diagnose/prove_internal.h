/* Internal: the parts of the rig proof (lib/diagnose/prove*.c). */
#ifndef AD_PROVE_INTERNAL_H
#define AD_PROVE_INTERNAL_H

#include "anchordem/diagnose_rig.h"

/* The noise of the proof's data at every time of the first baseline seed: the seeds' mean
 * force (and anchor forces) and σ² = σ_sensor² + (1 + 1/n) × the seeds' variance averaged
 * over the curve (the diagnosis's noise model; with_scatter 0: the sensor's σ alone, as for
 * a recording compared with the run of its own cast). */
typedef struct pv_noise {
    size_t n;
    const double *t;       /* the first seed's times (a view) */
    double *mean[3];       /* force_N, anchor1_force_N, anchor2_force_N */
    double *sigma[3];
    ad_recording *mean_rec; /* the mean as a recording (the first seed's metadata) */
} pv_noise;
ad_status pv_noise_make(const ad_rig_bank *bank, double sensor_sd_N, int with_scatter, pv_noise *out);
void pv_noise_free(pv_noise *n);

/* Floors of every effect parameter (rep->floor): the smallest distance from the null value
 * at which a pilot diagnosis accepts the effect (prove_floor.c), on each of n_pilots pilot
 * casts (prove.c: pilot_cast_kept; pilot_rigs their rigs, run again with a simulator option when
 * def->floor_dem), and their median (rep->floor_pilot holds each pilot's);
 * rep->floor_threshold: the median of the pilots' bootstrap thresholds; with
 * def->calibrate_emulator_noise, the emulator term's scale measured on pilot 0 first
 * (rep->emulator_noise_scale, pilot_excess_N, pilot_term_N), the floors then with it. */
ad_status pv_floors(const ad_rig_proof_def *def, const ad_rig_def *model, const ad_rig_bank *bank,
                    const ad_recording *const *pilot_casts, const ad_rig_def *pilot_rigs, int n_pilots,
                    const pv_noise *noise, ad_rig_proof_report *rep);

/* What pv_floors puts in rep, kept in a file under a key (prove_floors_kept.c): written
 * exactly (hexadecimal floats), read back only when the file's key and pilot count are
 * these (returns 1; else 0 and rep untouched). */
ad_status pv_floors_write(const char *path, unsigned long long key, const ad_rig_proof_report *rep);
int pv_floors_read(const char *path, unsigned long long key, int pilots, ad_rig_proof_report *rep);


/* Parameter k of effect e at distance delta from its null value (a factor: exp(±delta) ×
 * null), sign +1 or −1. */
double pv_param_at(int effect, int k, double delta, int sign);
/* The side of its null value a parameter is planted on: +1 or −1. */
int pv_plant_sign(int effect, int k);

/* ---- one case's truth ---- */
enum { PV_NULL = 0, PV_SINGLE = 1, PV_PAIR = 2, PV_OUTSIDE = 3 };
enum { PV_CLIP = 0, PV_STICK_SLIP = 1, PV_CREEP = 2 };

typedef struct pv_case {
    int kind;
    int effect[2];                       /* planted effects (PV_SINGLE: [0]; PV_PAIR: both) */
    int param[2];                        /* the planted parameter of each */
    double value[2][AD_EFFECT_MAX_PARAMS]; /* all parameters of each (null but the planted) */
    double strength[2];                  /* planted distance / floor */
    int outside;                         /* PV_OUTSIDE: which disturbance */
    double outside_value[2];
    double theta;                        /* the lab's bond strength factor */
    unsigned long lab_seed, sensor_seed;
} pv_case;

/* proof.md: the headline, the floors, the confusion matrix, power against strength and the
   cases one by one */
ad_status pv_write_report(const ad_rig_proof_def *d, const char *dir, const ad_rig_proof_report *rep,
                          const pv_case *cs, const ad_diagnosis_summary *sum, const ad_rescore *fin);

#endif
