/* The bonds' part of a checkpoint (docs/checkpoints.md): every bond's particles, constants
 * (strengths with their Weibull and region factors included), state, intact flag and last
 * stress ratio, the break counters and the broken-bond log. The incident index and the
 * step's derived constants are rebuilt on reading (ad_bonds_resize_rows), as ad_bonds_clone
 * does, and the pair map before the next step. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bond/bonds.h"
#include "record/checkpoint_io.h"

/* Bytes one bond and one log entry take at least in the section. */
#define BOND_BYTES (4 + 4 + 9 * 8 + BS_COUNT * 8 + 1 + 1 + 4)
#define LOG_BYTES (8 + 3 * 8 + 8 + 8 + 4)

static void io_const(ad_ck *c, ad_bond_const *k)
{
    ad_ck_f64(c, &k->radius);
    ad_ck_f64(c, &k->area);
    ad_ck_f64(c, &k->polar);
    ad_ck_f64(c, &k->sn);
    ad_ck_f64(c, &k->st);
    ad_ck_f64(c, &k->sigma_c);
    ad_ck_f64(c, &k->tau_c);
    ad_ck_f64(c, &k->r0);
    ad_ck_f64(c, &k->damping);
}

static void io_log(ad_ck *c, ad_broken_bond *e)
{
    ad_ck_f64(c, &e->time_s);
    ad_ck_vec3(c, &e->position_m);
    ad_ck_i64(c, &e->id_a);
    ad_ck_i64(c, &e->id_b);
    ad_ck_int(c, &e->mode);
}

/* The scalars and arrays, for a struct whose arrays hold n bonds and n_log entries. */
static void io_bonds(ad_ck *c, ad_bonds *bs)
{
    const size_t n = bs->n;
    ad_ck_u32v(c, bs->pa, n);
    ad_ck_u32v(c, bs->pb, n);
    for (size_t k = 0; k < n; k++)
        io_const(c, &bs->c[k]);
    for (int q = 0; q < BS_COUNT; q++) /* by component, as the format has it */
        for (size_t k = 0; k < n; k++)
            ad_ck_f64(c, &bs->st[BS_COUNT * k + (size_t)q]);
    ad_ck_u8v(c, bs->alive, n);
    ad_ck_u8v(c, bs->broke_now, n);
    ad_ck_bytes(c, bs->ratio, n * sizeof(float));
}

static void io_head(ad_ck *c, ad_bonds *bs)
{
    ad_ck_size(c, &bs->n_rows);
    ad_ck_f64(c, &bs->stressed_fraction);
    ad_ck_f64(c, &bs->critical_step);
    ad_ck_size(c, &bs->broken_tension);
    ad_ck_size(c, &bs->broken_shear);
}

void ad_bonds_ck_write(ad_ck *c, const ad_bonds *bonds)
{
    ad_bonds *bs = (ad_bonds *)bonds; /* the writer only reads through the field pointers */
    ad_ck_begin(c, AD_CK_BONDS, AD_CK_REQUIRED, "bonds");
    io_head(c, bs);
    ad_ck_count(c, &bs->n, BOND_BYTES, UINT32_MAX / 2 - 1, "bond count");
    io_bonds(c, bs);
    ad_ck_count(c, &bs->n_log, LOG_BYTES, SIZE_MAX / sizeof(ad_broken_bond), "broken-bond log length");
    for (size_t k = 0; k < bs->n_log; k++)
        io_log(c, &bs->log[k]);
    ad_ck_end(c);
}

static int positive(double v) { return v > 0 && isfinite(v); }

static void check(ad_ck *c, const ad_bonds *bs, size_t n_particles)
{
    ad_ck_expect(c, bs->n_rows <= n_particles, "%zu index rows for %zu particles", bs->n_rows, n_particles);
    ad_ck_expect(c, bs->stressed_fraction > 0 && bs->stressed_fraction <= 1,
                 "stressed_fraction = %g; must be in (0, 1]", bs->stressed_fraction);
    ad_ck_expect(c, !isnan(bs->critical_step) && bs->critical_step > 0, "critical step = %g s; must be > 0",
                 bs->critical_step);
    for (size_t k = 0; k < bs->n && ad_ck_ok(c); k++) {
        const ad_bond_const *q = &bs->c[k];
        ad_ck_expect(c, bs->pa[k] < bs->n_rows && bs->pb[k] < bs->n_rows && bs->pa[k] != bs->pb[k],
                     "bond %zu: particles %u and %u of %zu", k, (unsigned)bs->pa[k], (unsigned)bs->pb[k],
                     bs->n_rows);
        ad_ck_expect(c, positive(q->radius) && positive(q->area) && positive(q->polar) && positive(q->sn) &&
                            positive(q->st) && positive(q->sigma_c) && positive(q->tau_c) && positive(q->r0) &&
                            q->damping >= 0 && isfinite(q->damping),
                     "bond %zu: a constant is not finite and > 0", k);
        int ok = bs->alive[k] <= 1 && bs->broke_now[k] == 0 && isfinite(bs->ratio[k]);
        for (int s = 0; s < BS_COUNT; s++)
            ok = ok && isfinite(bs->st[BS_COUNT * k + (size_t)s]);
        ad_ck_expect(c, ok, "bond %zu: state not finite or flags out of range", k);
    }
    for (size_t k = 0; k < bs->n_log && ad_ck_ok(c); k++) {
        const ad_broken_bond *e = &bs->log[k];
        ad_ck_expect(c, (e->mode == 1 || e->mode == 2) && isfinite(e->time_s) && isfinite(e->position_m.x) &&
                            isfinite(e->position_m.y) && isfinite(e->position_m.z),
                     "broken-bond log entry %zu malformed", k);
    }
}

ad_status ad_bonds_ck_read(ad_ck *c, size_t n_particles, ad_bonds **out)
{
    *out = NULL;
    if (!ad_ck_enter(c, AD_CK_BONDS, 1, "bonds"))
        return c->status;
    ad_bonds *bs = calloc(1, sizeof *bs);
    if (!bs)
        return ad_ck_fail(c, AD_ERR_NOMEM, "no memory for the bonds");
    io_head(c, bs);
    size_t n = 0;
    ad_ck_count(c, &n, BOND_BYTES, UINT32_MAX / 2 - 1, "bond count");
    if (ad_ck_ok(c)) {
        const size_t cap = n ? n : 1;
        int ok = 1;
#define ALLOC(p, per) ok = ok && ((p) = malloc(cap * (per))) != NULL
        ALLOC(bs->pa, sizeof(uint32_t));
        ALLOC(bs->pb, sizeof(uint32_t));
        ALLOC(bs->c, sizeof(ad_bond_const));
        ok = ok && (bs->st = aligned_alloc(64, cap * BS_COUNT * sizeof(double))) != NULL;
        ALLOC(bs->alive, 1);
        ALLOC(bs->broke_now, 1);
        ALLOC(bs->ratio, sizeof(float));
        for (int q = 0; q < BF_COUNT; q++)
            ALLOC(bs->fv[q], sizeof(double));
#undef ALLOC
        bs->cap = cap;
        if (!ok)
            ad_ck_fail(c, AD_ERR_NOMEM, "no memory for %zu bonds", n);
        else
            bs->n = n;
    }
    io_bonds(c, bs);
    size_t n_log = 0;
    ad_ck_count(c, &n_log, LOG_BYTES, SIZE_MAX / sizeof(ad_broken_bond), "broken-bond log length");
    if (ad_ck_ok(c) && n_log) {
        bs->log = malloc(n_log * sizeof *bs->log);
        if (!bs->log)
            ad_ck_fail(c, AD_ERR_NOMEM, "no memory for %zu log entries", n_log);
        else
            bs->n_log = bs->cap_log = n_log;
    }
    for (size_t k = 0; k < bs->n_log; k++)
        io_log(c, &bs->log[k]);
    check(c, bs, n_particles);
    if (ad_ck_ok(c) && ad_bonds_resize_rows(bs, bs->n_rows) != 0)
        ad_ck_fail(c, AD_ERR_NOMEM, "no memory for the bond index");
    ad_ck_leave(c);
    if (!ad_ck_ok(c)) {
        ad_bonds_free(bs);
        return c->status;
    }
    *out = bs;
    return AD_OK;
}
