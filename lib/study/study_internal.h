/* Internal: what the study's files share. */
#ifndef AD_STUDY_INTERNAL_H
#define AD_STUDY_INTERNAL_H

#include "anchordem/study.h"

/* The point of direction (h, v) (v = 0 matches any h: a vertical load is one direction), or
 * NULL. */
const ad_region_point *ad_region_point_find(const ad_stable_region *r, double h_deg, double v_deg);
/* The middle of a point's bracket (its stable end if nothing failed): the value plotted. */
double ad_region_point_mid(const ad_region_point *p);

#endif
