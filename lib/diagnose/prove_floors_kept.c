/* The proof's floors kept beside its bank (bank/floors.txt): measured once per model, bank,
 * pilots and diagnosis settings, read back by a proof started again, by another case seed on
 * a copy of the bank, and by the shares of the labs. Values as C99 hexadecimal floats (%a),
 * so that a floor read back is the floor measured, bit for bit (the planted strengths are
 * multiples of it, and a lab is kept only when its line of the answers is unchanged). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/error.h"
#include "diagnose/prove_internal.h"

static void put(FILE *f, const char *name, const double *v, int n)
{
    fputs(name, f);
    for (int i = 0; i < n; i++)
        fprintf(f, " %a", v[i]);
    fputc('\n', f);
}

ad_status pv_floors_write(const char *path, unsigned long long key, const ad_rig_proof_report *rep)
{
    char tmp[1300];
    snprintf(tmp, sizeof tmp, "%s.next", path);
    FILE *f = fopen(tmp, "w");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s': %s", tmp, strerror(errno));
    const int np = rep->floor_pilots;
    fprintf(f, "floors %016llx pilots %d\n", key, np);
    put(f, "emulator_noise_scale", &rep->emulator_noise_scale, 1);
    put(f, "pilot_excess_N", &rep->pilot_excess_N, 1);
    put(f, "pilot_term_N", &rep->pilot_term_N, 1);
    put(f, "floor_threshold", &rep->floor_threshold, 1);
    put(f, "pilot_threshold", rep->pilot_threshold, np);
    put(f, "pilot_excess_each_N", rep->pilot_excess_each_N, np);
    put(f, "pilot_term_each_N", rep->pilot_term_each_N, np);
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < AD_EFFECT_MAX_PARAMS; k++) {
            double v[2 + AD_RIG_PROOF_MAX_PILOTS];
            v[0] = rep->floor[e][k];
            v[1] = rep->plant_max[e][k];
            for (int j = 0; j < np; j++)
                v[2 + j] = rep->floor_pilot[j][e][k];
            char name[40];
            snprintf(name, sizeof name, "floor %d %d", e, k);
            put(f, name, v, 2 + np);
        }
    const int bad = ferror(f);
    if (fclose(f) != 0 || bad || rename(tmp, path) != 0) {
        remove(tmp);
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s'", path);
    }
    return AD_OK;
}

/* one line "name v1 .. vn" into v; 0 if the line is not that */
static int get(FILE *f, const char *name, double *v, int n)
{
    char line[2048];
    if (!fgets(line, sizeof line, f))
        return 0;
    const size_t m = strlen(name);
    if (strncmp(line, name, m) != 0 || line[m] != ' ')
        return 0;
    char *p = line + m, *end;
    for (int i = 0; i < n; i++) {
        v[i] = strtod(p, &end); /* reads "inf" and "nan" as %a writes them */
        if (end == p)
            return 0;
        p = end;
    }
    while (*p == ' ')
        p++;
    return *p == '\n' || *p == 0;
}

int pv_floors_read(const char *path, unsigned long long key, int pilots, ad_rig_proof_report *rep)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char want[80], have[80] = "";
    snprintf(want, sizeof want, "floors %016llx pilots %d\n", key, pilots);
    ad_rig_proof_report r = *rep;
    r.floor_pilots = pilots;
    int ok = fgets(have, sizeof have, f) && !strcmp(have, want) && get(f, "emulator_noise_scale", &r.emulator_noise_scale, 1) &&
             get(f, "pilot_excess_N", &r.pilot_excess_N, 1) && get(f, "pilot_term_N", &r.pilot_term_N, 1) &&
             get(f, "floor_threshold", &r.floor_threshold, 1) && get(f, "pilot_threshold", r.pilot_threshold, pilots) &&
             get(f, "pilot_excess_each_N", r.pilot_excess_each_N, pilots) &&
             get(f, "pilot_term_each_N", r.pilot_term_each_N, pilots);
    for (int e = 0; e < AD_EFFECT_COUNT && ok; e++)
        for (int k = 0; k < AD_EFFECT_MAX_PARAMS && ok; k++) {
            double v[2 + AD_RIG_PROOF_MAX_PILOTS];
            char name[40];
            snprintf(name, sizeof name, "floor %d %d", e, k);
            ok = get(f, name, v, 2 + pilots);
            if (ok) {
                r.floor[e][k] = v[0];
                r.plant_max[e][k] = v[1];
                for (int j = 0; j < pilots; j++)
                    r.floor_pilot[j][e][k] = v[2 + j];
                for (int j = pilots; j < AD_RIG_PROOF_MAX_PILOTS; j++)
                    r.floor_pilot[j][e][k] = NAN;
            }
        }
    fclose(f);
    if (ok)
        *rep = r;
    return ok;
}
