/* Recording names: the unit table, column-name and metadata-key rules, typed metadata keys. */
#include <math.h>
#include <string.h>

#include "record/recording_internal.h"

/* The units a name may end in (docs/recordings.md lists them with their meaning). */
static const char *const units[] = {
    "s",    "m",     "kg",  "N",   "Pa",    "J",    "W",  "Hz", "rad",
    "deg",  "m_s",   "m_s2", "rad_s", "N_m", "Nm",  "N_s", "kg_m3", "1",
    "count",
};
#define N_UNITS (sizeof units / sizeof units[0])

/* The longest unit u with name = <quantity>_<u>, quantity non-empty and not ending in '_'. */
const char *ad_recording_unit_of(const char *name)
{
    if (!name)
        return NULL;
    size_t n = strlen(name);
    const char *best = NULL;
    size_t best_len = 0;
    for (size_t k = 0; k < N_UNITS; k++) {
        size_t u = strlen(units[k]);
        if (n < u + 2 || u <= best_len)
            continue;
        const char *tail = name + n - u;
        if (tail[-1] != '_' || strcmp(tail, units[k]) != 0)
            continue;
        size_t q = n - u - 1; /* quantity length */
        if (q == 0 || name[q - 1] == '_')
            continue;
        best = units[k];
        best_len = u;
    }
    return best;
}

int rec_is_name_char(int c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_';
}

int rec_is_key_char(int c) { return rec_is_name_char(c) || c == '.' || c == '-'; }

const char *rec_column_name_problem(const char *name)
{
    if (!*name)
        return "the column name is empty";
    if (strlen(name) >= AD_RECORDING_NAME_MAX)
        return "the column name is too long (at most 127 bytes)";
    for (const char *p = name; *p; p++)
        if (!rec_is_name_char((unsigned char)*p))
            return "the column name holds a character outside [A-Za-z0-9_]";
    if (!ad_recording_unit_of(name))
        return "the column name ends in no known unit (`<quantity>_<unit>`, units: s m kg N "
               "Pa J W Hz rad deg m_s m_s2 rad_s N_m Nm N_s kg_m3 1 count)";
    return NULL;
}

const char *rec_meta_key_problem(const char *key)
{
    if (!*key)
        return "the metadata key is empty";
    if (strlen(key) >= AD_RECORDING_NAME_MAX)
        return "the metadata key is too long (at most 127 bytes)";
    for (const char *p = key; *p; p++)
        if (!rec_is_key_char((unsigned char)*p))
            return "the metadata key holds a character outside [A-Za-z0-9_.-]";
    return NULL;
}

/* ---- typed keys ---- */
typedef enum { T_TEXT, T_NUM, T_INT } meta_type;
typedef struct {
    const char *key;
    meta_type type;
    double lo, hi;        /* closed range for T_NUM and T_INT */
    int lo_open;          /* lo excluded */
    const char *expected; /* for the message */
} typed_key;

static const typed_key typed[] = {
    {"source", T_TEXT, 0, 0, 0, "a non-empty text"},
    {"depth_m", T_NUM, 0, HUGE_VAL, 0, "a finite number >= 0 (m)"},
    {"inclination_deg", T_NUM, -180, 180, 0, "a number in [-180, 180] (deg)"},
    {"sample_rate_Hz", T_NUM, 0, HUGE_VAL, 1, "a finite number > 0 (Hz)"},
    {"anchor_count", T_INT, 0, 1e9, 0, "an integer in [0, 1000000000]"},
};

const char *rec_meta_value_expected(const char *key, const char *value)
{
    for (size_t k = 0; k < sizeof typed / sizeof typed[0]; k++) {
        const typed_key *t = &typed[k];
        if (strcmp(key, t->key) != 0)
            continue;
        if (t->type == T_TEXT)
            return *value ? NULL : t->expected;
        double v;
        if (t->type == T_NUM) {
            if (rec_parse_double(value, &v) != REC_NUM_OK)
                return t->expected;
        } else {
            long l;
            if (rec_parse_long(value, &l) != REC_NUM_OK)
                return t->expected;
            v = (double)l;
        }
        if (!(v <= t->hi) || !(t->lo_open ? v > t->lo : v >= t->lo))
            return t->expected;
        return NULL;
    }
    return NULL;
}
