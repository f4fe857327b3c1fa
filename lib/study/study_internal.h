/* Internal: what the study's files share. */
#ifndef AD_STUDY_INTERNAL_H
#define AD_STUDY_INTERNAL_H

#include <stdint.h>

#include "anchordem/study.h"
#include "study/journal.h"

/* The point of direction (h, v) (v = 0 matches any h: a vertical load is one direction), or
 * NULL. */
const ad_region_point *ad_region_point_find(const ad_stable_region *r, double h_deg, double v_deg);
/* The middle of a point's bracket (its stable end if nothing failed): the value plotted. */
double ad_region_point_mid(const ad_region_point *p);

/* Runs one trial (ad_scenario_run's contract); a stand-in lets the tests drive the journaled
 * search with a synthetic trial. */
typedef ad_status (*ad_trial_runner)(const ad_scenario_def *def, const ad_bed *bed, const ad_probe *probe,
                                     ad_scenario_result *result, void *user);
/* ad_critical_force with an open journal (NULL: none; def->journal_path is not looked at)
 * and a trial runner (NULL: ad_scenario_run; else bed and probe may be NULL). */
ad_status ad_critical_force_journaled(const ad_critical_def *def, const ad_bed *bed, const ad_probe *probe,
                                      double horizontal_deg, double vertical_deg, ad_journal *journal,
                                      ad_trial_runner run, void *run_user, ad_critical_result *out);
/* The def hash of a critical-force journal: the prepared bed's state hash, time step and
 * particle count, the probe's parts and body states, the trial template's load onset and
 * rise, stop rules, gravity and sample interval (not what a trial's key gives). */
ad_status ad_critical_journal_hash(const ad_critical_def *def, const ad_bed *bed, const ad_probe *probe,
                                   uint64_t *hash);

#endif
