/* Internal: the probe's coupling data (shapes, the bed they live in, the builder's parts),
 * kept in ad_probe.ext and owned by couple.c. */
#ifndef AD_PROBE_COUPLE_H
#define AD_PROBE_COUPLE_H

#include "anchordem/probe.h"

typedef struct ad_probe_shape {
    int body;
    ad_shape_def def;
    ad_vec3 offset;        /* local origin in the body frame (from the centre of mass) */
    ad_quat orientation;   /* shape local → body */
    int wall;              /* bed wall index once attached, else −1 */
} ad_probe_shape;

typedef struct ad_probe_couple {
    int n_shape;
    ad_probe_shape shape[AD_MAX_SHAPES];
    ad_bed *bed;           /* attached bed (not owned) */
    ad_probe_load_fn load_fn;
    void *load_user;
    int held;              /* 1: bodies keep their poses (a fixture) */
    int has_parts;
    ad_probe_parts parts;  /* from ad_probe_build */
} ad_probe_couple;

/* The probe's coupling data, created on first use; NULL only when out of memory. */
ad_probe_couple *ad_probe_couple_get(ad_probe *p);
const ad_probe_couple *ad_probe_couple_peek(const ad_probe *p);
/* Binds a probe whose shapes already are walls of bed (a probe read from a checkpoint with
 * its bed) and installs its step hook, as ad_probe_attach does after adding the shapes. */
ad_status ad_probe_reattach(ad_probe *p, ad_bed *bed);

#endif
