/* Materials files — the calibrations' product: `[name]` sections of `key = value` lines,
 * strict reader, exact writer. Lives in calib/ because it validates with the bed and bond
 * modules (record/ may use common only). */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/materials.h"
#include "bed/bed_internal.h"

ad_material_record ad_material_record_default(void)
{
    ad_material_record r;
    memset(&r, 0, sizeof r);
    r.contact = ad_contact_def_default();
    r.contact_wall = r.contact;
    r.bond = ad_bond_model_def_default();
    return r;
}

typedef enum { K_NUM, K_INT, K_MODEL, K_TEXT } key_kind;
typedef enum { G_MAT, G_CONTACT, G_WALL, G_BOND, G_OTHER } key_group;

typedef struct key_desc {
    const char *key;
    key_kind kind;
    key_group group;
    int required;     /* within its group (bond keys: when any bond key is present) */
    size_t offset;    /* into ad_material_record */
} key_desc;

#define R(f) offsetof(ad_material_record, f)
static const key_desc keys[] = {
    {"density_kg_m3", K_NUM, G_MAT, 1, R(material.density_kg_m3)},
    {"shear_modulus_Pa", K_NUM, G_MAT, 1, R(material.shear_modulus_Pa)},
    {"poisson_ratio", K_NUM, G_MAT, 1, R(material.poisson_ratio)},
    {"restitution", K_NUM, G_CONTACT, 1, R(contact.restitution)},
    {"sliding_friction", K_NUM, G_CONTACT, 1, R(contact.sliding_friction)},
    {"rolling_friction", K_NUM, G_CONTACT, 1, R(contact.rolling_friction)},
    {"rolling_model", K_MODEL, G_CONTACT, 1, R(contact.rolling_model)},
    {"rolling_damping_ratio", K_NUM, G_CONTACT, 0, R(contact.rolling_damping_ratio)},
    {"clamp_attractive_normal", K_INT, G_CONTACT, 0, R(contact.clamp_attractive_normal)},
    {"wall_restitution", K_NUM, G_WALL, 0, R(contact_wall.restitution)},
    {"wall_sliding_friction", K_NUM, G_WALL, 0, R(contact_wall.sliding_friction)},
    {"wall_rolling_friction", K_NUM, G_WALL, 0, R(contact_wall.rolling_friction)},
    {"wall_rolling_model", K_MODEL, G_WALL, 0, R(contact_wall.rolling_model)},
    {"particle_radius_m", K_NUM, G_OTHER, 0, R(particle_radius_m)},
    {"bond_normal_stiffness_N_m3", K_NUM, G_BOND, 1, R(bond.normal_stiffness_N_m3)},
    {"bond_shear_stiffness_N_m3", K_NUM, G_BOND, 1, R(bond.shear_stiffness_N_m3)},
    {"bond_critical_normal_stress_Pa", K_NUM, G_BOND, 1, R(bond.critical_normal_stress_Pa)},
    {"bond_critical_shear_stress_Pa", K_NUM, G_BOND, 1, R(bond.critical_shear_stress_Pa)},
    {"bond_disk_scale", K_NUM, G_BOND, 0, R(bond.disk_scale)},
    {"bond_contact_radius_ratio", K_NUM, G_BOND, 0, R(bond.contact_radius_ratio)},
    {"bond_damping_ratio", K_NUM, G_BOND, 0, R(bond.damping_ratio)},
    {"bond_weibull_modulus", K_NUM, G_BOND, 0, R(bond.weibull_modulus)},
    {"note", K_TEXT, G_OTHER, 0, R(note)},
};
#define N_KEYS (int)(sizeof keys / sizeof keys[0])
static const char *model_names[] = {"none", "A", "C"};

static char *trim(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1]))
        *--e = '\0';
    return s;
}

static int valid_name(const char *s)
{
    if (!*s || strlen(s) >= AD_MATERIAL_NAME_MAX)
        return 0;
    for (; *s; s++)
        if (!isalnum((unsigned char)*s) && *s != '_' && *s != '-')
            return 0;
    return 1;
}

/* Validates a complete record (ranges through the library's own checks). */
static ad_status check_record(const char *path, const ad_material_record *r)
{
    ad_errbuf e;
    ad_status st;
    if ((st = ad_material_check(&e, &r->material)) != AD_OK ||
        (st = ad_contact_check(&e, &r->contact)) != AD_OK || (st = ad_contact_check(&e, &r->contact_wall)) != AD_OK)
        return ad_fail(NULL, st, "%s: [%s]: %s", path, r->name, e.msg);
    if (!(r->particle_radius_m >= 0 && isfinite(r->particle_radius_m)))
        return ad_fail(NULL, AD_ERR_INVALID, "%s: [%s]: particle_radius_m = %g m; must be >= 0", path, r->name,
                       r->particle_radius_m);
    if (r->has_bond) {
        ad_bond_model *m = NULL;
        st = ad_bond_model_create(&r->bond, &m);
        ad_bond_model_destroy(m);
        if (st != AD_OK) {
            char msg[AD_ERRMSG_LEN];
            snprintf(msg, sizeof msg, "%s", ad_last_error());
            return ad_fail(NULL, st, "%s: [%s]: %s", path, r->name, msg);
        }
    }
    return AD_OK;
}

/* End of a section: required keys present, wall contact defaulted, ranges valid. */
static ad_status close_section(const char *path, ad_material_record *r, const unsigned char *seen)
{
    for (int k = 0; k < N_KEYS; k++) {
        if (seen[k] || !keys[k].required)
            continue;
        if (keys[k].group == G_BOND && !r->has_bond)
            continue;
        return ad_fail(NULL, AD_ERR_FORMAT, "%s: [%s]: required key '%s' is missing", path, r->name, keys[k].key);
    }
    /* wall contact: the particle–particle value unless given */
    if (!seen[9])
        r->contact_wall.restitution = r->contact.restitution;
    if (!seen[10])
        r->contact_wall.sliding_friction = r->contact.sliding_friction;
    if (!seen[11])
        r->contact_wall.rolling_friction = r->contact.rolling_friction;
    if (!seen[12])
        r->contact_wall.rolling_model = r->contact.rolling_model;
    r->contact_wall.rolling_damping_ratio = r->contact.rolling_damping_ratio;
    r->contact_wall.clamp_attractive_normal = r->contact.clamp_attractive_normal;
    return check_record(path, r);
}

ad_status ad_materials_read(const char *path, ad_material_record *out, int capacity, int *n_out)
{
    if (!path || !out || !n_out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_materials_read: NULL argument");
    *n_out = 0;
    FILE *f = fopen(path, "r");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    char line[1024];
    int n = 0, lineno = 0;
    unsigned char seen[N_KEYS] = {0};
    ad_status st = AD_OK;
    ad_material_record *cur = NULL;
    while (st == AD_OK && fgets(line, sizeof line, f)) {
        lineno++;
        if (!strchr(line, '\n') && !feof(f)) {
            st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: line longer than %zu characters", path, lineno, sizeof line - 2);
            break;
        }
        char *s = trim(line);
        if (*s == '\0' || *s == '#')
            continue;
        if (*s == '[') {
            char *e = strchr(s, ']');
            if (!e || e[1] != '\0') {
                st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: malformed section header '%s'", path, lineno, s);
                break;
            }
            *e = '\0';
            char *name = trim(s + 1);
            if (!valid_name(name)) {
                st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: section name '%s': use 1-%d of [A-Za-z0-9_-]", path,
                             lineno, name, AD_MATERIAL_NAME_MAX - 1);
                break;
            }
            if (ad_materials_find(out, n, name)) {
                st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: section [%s] appears twice", path, lineno, name);
                break;
            }
            if (cur && (st = close_section(path, cur, seen)) != AD_OK)
                break;
            if (n >= capacity) {
                st = ad_fail(NULL, AD_ERR_CAPACITY, "%s:%d: more than %d materials", path, lineno, capacity);
                break;
            }
            cur = &out[n++];
            *cur = ad_material_record_default();
            snprintf(cur->name, sizeof cur->name, "%s", name);
            memset(seen, 0, sizeof seen);
            continue;
        }
        char *eq = strchr(s, '=');
        if (!eq) {
            st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: expected 'key = value' or '[name]', got '%s'", path, lineno, s);
            break;
        }
        if (!cur) {
            st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: key outside a [material] section", path, lineno);
            break;
        }
        *eq = '\0';
        char *key = trim(s), *val = trim(eq + 1);
        int k;
        for (k = 0; k < N_KEYS; k++)
            if (!strcmp(keys[k].key, key))
                break;
        if (k == N_KEYS) {
            st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: unknown key '%s'", path, lineno, key);
            break;
        }
        if (seen[k]) {
            st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: key '%s' given twice in [%s]", path, lineno, key, cur->name);
            break;
        }
        seen[k] = 1;
        char *dst = (char *)cur + keys[k].offset;
        if (keys[k].kind == K_TEXT) {
            if (strlen(val) >= AD_MATERIAL_NOTE_MAX) {
                st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: note longer than %d characters", path, lineno,
                             AD_MATERIAL_NOTE_MAX - 1);
                break;
            }
            snprintf(dst, AD_MATERIAL_NOTE_MAX, "%s", val);
        } else if (keys[k].kind == K_MODEL) {
            int m;
            for (m = 0; m < 3; m++)
                if (!strcmp(val, model_names[m]))
                    break;
            if (m == 3) {
                st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: %s = '%s'; must be none, A or C", path, lineno, key, val);
                break;
            }
            ad_rolling_model rm = (ad_rolling_model)m;
            memcpy(dst, &rm, sizeof rm);
        } else {
            char *end;
            errno = 0;
            double v = strtod(val, &end);
            if (end == val || *end != '\0' || errno == ERANGE || !isfinite(v)) {
                st = ad_fail(NULL, AD_ERR_FORMAT, "%s:%d: %s = '%s' is not a finite number", path, lineno, key, val);
                break;
            }
            if (keys[k].kind == K_INT) {
                if (v != 0 && v != 1) {
                    st = ad_fail(NULL, AD_ERR_INVALID, "%s:%d: %s = %s; must be 0 or 1", path, lineno, key, val);
                    break;
                }
                int iv = (int)v;
                memcpy(dst, &iv, sizeof iv);
            } else {
                memcpy(dst, &v, sizeof v);
            }
            if (keys[k].group == G_BOND)
                cur->has_bond = 1;
        }
    }
    if (st == AD_OK && ferror(f))
        st = ad_fail(NULL, AD_ERR_IO, "%s: read error", path);
    fclose(f);
    if (st == AD_OK && cur)
        st = close_section(path, cur, seen);
    *n_out = st == AD_OK ? n : 0;
    return st;
}

const ad_material_record *ad_materials_find(const ad_material_record *r, int n, const char *name)
{
    if (!r || !name)
        return NULL;
    for (int k = 0; k < n; k++)
        if (!strcmp(r[k].name, name))
            return &r[k];
    return NULL;
}

ad_status ad_materials_load(const char *path, const char *name, ad_material_record *out)
{
    if (!path || !name || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_materials_load: NULL argument");
    enum { CAP = 64 };
    ad_material_record *recs = malloc(CAP * sizeof *recs);
    if (!recs)
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_materials_load: no memory");
    int n = 0;
    ad_status st = ad_materials_read(path, recs, CAP, &n);
    const ad_material_record *r = st == AD_OK ? ad_materials_find(recs, n, name) : NULL;
    if (r)
        *out = *r;
    else if (st == AD_OK) {
        char names[256] = "";
        for (int k = 0; k < n; k++)
            snprintf(names + strlen(names), sizeof names - strlen(names), "%s%s", k ? ", " : "", recs[k].name);
        st = ad_fail(NULL, AD_ERR_INVALID, "material '%s' is not in '%s' (it has: %s)", name, path, names);
    }
    free(recs);
    return st;
}

ad_status ad_materials_write(const char *path, const ad_material_record *r, int n)
{
    if (!path || (!r && n > 0))
        return ad_fail(NULL, AD_ERR_NULL, "ad_materials_write: NULL argument");
    if (n < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_materials_write: n = %d; must be >= 0", n);
    for (int k = 0; k < n; k++) {
        if (!valid_name(r[k].name))
            return ad_fail(NULL, AD_ERR_INVALID, "materials: record %d name '%s': use 1-%d of [A-Za-z0-9_-]", k,
                           r[k].name, AD_MATERIAL_NAME_MAX - 1);
        if (strchr(r[k].note, '\n'))
            return ad_fail(NULL, AD_ERR_INVALID, "materials: [%s] note contains a newline", r[k].name);
        AD_TRY(check_record(path, &r[k]));
    }
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
        return ad_fail(NULL, AD_ERR_INVALID, "materials: path too long");
    FILE *f = fopen(tmp, "w");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "%s: cannot create: %s", tmp, strerror(errno));
    int bad = fprintf(f, "# libanchordem materials v1 (SI units; the key names the unit)\n") < 0;
    for (int q = 0; q < n; q++) {
        bad |= fprintf(f, "\n[%s]\n", r[q].name) < 0;
        for (int k = 0; k < N_KEYS; k++) {
            if (keys[k].group == G_BOND && !r[q].has_bond)
                continue;
            const char *src = (const char *)&r[q] + keys[k].offset;
            if (keys[k].kind == K_TEXT) {
                if (src[0])
                    bad |= fprintf(f, "%s = %s\n", keys[k].key, src) < 0;
            } else if (keys[k].kind == K_MODEL) {
                ad_rolling_model m;
                memcpy(&m, src, sizeof m);
                bad |= fprintf(f, "%s = %s\n", keys[k].key, model_names[m]) < 0;
            } else if (keys[k].kind == K_INT) {
                int v;
                memcpy(&v, src, sizeof v);
                bad |= fprintf(f, "%s = %d\n", keys[k].key, v) < 0;
            } else {
                double v;
                memcpy(&v, src, sizeof v);
                /* the shortest of 15 or 17 digits that reads back to the same bits */
                char num[40];
                snprintf(num, sizeof num, "%.15g", v);
                if (strtod(num, NULL) != v)
                    snprintf(num, sizeof num, "%.17g", v);
                bad |= fprintf(f, "%s = %s\n", keys[k].key, num) < 0;
            }
        }
    }
    bad |= fflush(f) != 0;
    bad |= fclose(f) != 0;
    if (bad || rename(tmp, path) != 0) {
        remove(tmp);
        return ad_fail(NULL, AD_ERR_IO, "%s: write failed", path);
    }
    return AD_OK;
}
