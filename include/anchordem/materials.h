/* libanchordem — materials files: calibrated material parameters as `key = value` text, one
 * `[name]` section per material, validated strictly on read.
 *
 *   # libanchordem materials v1
 *   [regolith]
 *   density_kg_m3 = 2600
 *   shear_modulus_Pa = 1e8
 *   ...
 *
 * Every value is SI (the key says the unit). The reader refuses unknown keys, duplicate
 * keys or sections, missing required keys, unparsable or non-finite numbers and values
 * outside their valid range, with the file, line and key in the message (AD_ERR_FORMAT or
 * AD_ERR_INVALID). The writer prints each double with 15 significant digits, or 17 where 15
 * would not read back to the same bits: a written file reads back exactly.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_MATERIALS_H
#define ANCHORDEM_MATERIALS_H

#include "base.h"
#include "bond.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AD_MATERIAL_NAME_MAX 64
#define AD_MATERIAL_NOTE_MAX 256

typedef struct ad_material_record {
    char name[AD_MATERIAL_NAME_MAX];     /* section name: [A-Za-z0-9_-]+ */
    ad_material_def material;            /* required: G, ν, ρ */
    ad_contact_def contact;              /* particle–particle (required: e, μ_s, μ_r, model) */
    ad_contact_def contact_wall;         /* particle–steel (defaults: as particle–particle) */
    double particle_radius_m;            /* the size it was calibrated at (0: not stated) */
    int has_bond;                        /* 1 if bond_* keys are present (then all required) */
    ad_bond_model_def bond;
    char note[AD_MATERIAL_NOTE_MAX];     /* free text: the command that made it, targets … */
} ad_material_record;

/* A record with defaults: no name, zeros for the required material keys. */
ad_material_record ad_material_record_default(void);

/* Writes n records to path (temporary file + rename). */
ad_status ad_materials_write(const char *path, const ad_material_record *records, int n);
/* Reads up to capacity records; *n receives the count. */
ad_status ad_materials_read(const char *path, ad_material_record *records, int capacity, int *n);
/* Finds a record by name in an array (NULL if absent). */
const ad_material_record *ad_materials_find(const ad_material_record *records, int n, const char *name);
/* Reads the materials file at path and copies the record called name into *out: the reader's
 * errors, or AD_ERR_INVALID "material 'name' is not in 'path'" (the message lists the names
 * it has). */
ad_status ad_materials_load(const char *path, const char *name, ad_material_record *out);

#ifdef __cplusplus
}
#endif
#endif
