/* Internal: the uniaxial compression test split into its preparation and its loading, so
 * that a calibration loop packs the specimen once and bonds/loads copies of it. */
#ifndef AD_CALIB_INTERNAL_H
#define AD_CALIB_INTERNAL_H

#include "anchordem/calib.h"

/* Validates every field of the def (message names the field, value and range). */
ad_status ad_ucs_check_def(const ad_ucs_def *d);
/* Packs the unbonded specimen in its mould (materials: 0 particle, 1 platen); *overlap
 * (may be NULL) receives the packing's largest overlap ratio. */
ad_status ad_ucs_pack(const ad_ucs_def *d, ad_bed **out, double *overlap);
/* Bonds, relaxes and compresses a packed specimen; takes ownership of bed (kept in out on
 * success, destroyed on failure). out is zeroed first. */
ad_status ad_ucs_load(ad_bed *bed, const ad_ucs_def *d, ad_ucs_result *out);

/* Defaults shared by the calibration tests (domain.md §3.2): virtual regolith grains,
 * steel tooling, regolith–regolith contact (e 0.4, μ_s 0.6, μ_r 0.3 type C) and
 * regolith–steel contact (μ_s 0.5, μ_r 0.05). */
ad_material_def ad_calib_regolith(void);
ad_material_def ad_calib_steel(void);
ad_contact_def ad_calib_soil_contact(void);
ad_contact_def ad_calib_steel_contact(void);

/* Least-squares line h = a + c x (gsl_fit_linear) through the bins whose height h[k] is
 * finite and in [lo, hi]; xs, ys are n-entry scratch arrays. 1 on success, 0 with fewer than
 * 3 bins. */
int ad_repose_flank_fit(const double *x, const double *h, int n, double lo, double hi, double *xs, double *ys,
                        double *a, double *c);

#endif
