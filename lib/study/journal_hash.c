/* Def hashes for journals: every field of the material, contact, bond and radius defs. */
#include "anchordem/bond.h"
#include "anchordem/types.h"
#include "study/journal.h"

static void hash_region(ad_hash *s, const ad_region *r)
{
    ad_hash_int(s, r->type);
    const ad_vec3 v[4] = {r->lo, r->hi, r->base, r->axis};
    for (int k = 0; k < 4; k++) {
        ad_hash_double(s, v[k].x);
        ad_hash_double(s, v[k].y);
        ad_hash_double(s, v[k].z);
    }
    ad_hash_double(s, r->radius_m);
    ad_hash_double(s, r->height_m);
}

void ad_hash_material(ad_hash *s, const ad_material_def *m)
{
    ad_hash_double(s, m->shear_modulus_Pa);
    ad_hash_double(s, m->poisson_ratio);
    ad_hash_double(s, m->density_kg_m3);
}

void ad_hash_contact(ad_hash *s, const ad_contact_def *c)
{
    ad_hash_double(s, c->restitution);
    ad_hash_double(s, c->sliding_friction);
    ad_hash_double(s, c->rolling_friction);
    ad_hash_int(s, c->rolling_model);
    ad_hash_double(s, c->rolling_damping_ratio);
    ad_hash_int(s, c->clamp_attractive_normal);
}

void ad_hash_bond(ad_hash *s, const ad_bond_model_def *b)
{
    ad_hash_double(s, b->normal_stiffness_N_m3);
    ad_hash_double(s, b->shear_stiffness_N_m3);
    ad_hash_double(s, b->critical_normal_stress_Pa);
    ad_hash_double(s, b->critical_shear_stress_Pa);
    ad_hash_double(s, b->disk_scale);
    ad_hash_double(s, b->contact_radius_ratio);
    ad_hash_double(s, b->damping_ratio);
    ad_hash_double(s, b->weibull_modulus);
    ad_hash_int(s, (long long)b->seed);
    ad_hash_doubles(s, b->zone_strength_factor, AD_MAX_ZONES);
    ad_hash_doubles(s, b->zone_stiffness_factor, AD_MAX_ZONES);
    ad_hash_int(s, b->n_regions);
    for (int k = 0; k < b->n_regions && k < AD_MAX_BOND_REGIONS; k++) {
        hash_region(s, &b->regions[k].region);
        ad_hash_double(s, b->regions[k].strength_factor);
        ad_hash_double(s, b->regions[k].stiffness_factor);
    }
    ad_hash_double(s, b->stressed_fraction);
}

void ad_hash_radius(ad_hash *s, const ad_radius_dist *r)
{
    ad_hash_int(s, r->type);
    ad_hash_double(s, r->radius_m);
    ad_hash_double(s, r->min_m);
    ad_hash_double(s, r->max_m);
    ad_hash_double(s, r->mean_m);
    ad_hash_double(s, r->sd_m);
    ad_hash_int(s, r->n_discrete);
    for (int k = 0; k < r->n_discrete && k < AD_RADIUS_DISCRETE_MAX; k++) {
        ad_hash_double(s, r->discrete_radius_m[k]);
        ad_hash_double(s, r->discrete_fraction[k]);
    }
}
