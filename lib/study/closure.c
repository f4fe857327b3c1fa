/* Force-closure limit analysis: the largest load λ along d that contact forces inside the
 * anchors' capacity sets and the footpads' friction cones can balance (forces and moments
 * about the centre of mass), a linear programme solved with GLPK's simplex
 * (grasp statics: Prattichizzo & Trinkle, Springer Handbook of Robotics, ch. 28;
 * linearised cones as m-sided pyramids). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <glpk.h>

#include "anchordem/study.h"
#include "common/error.h"
#include "common/vec3.h"
#include "probe/couple.h"
#include "probe/probe_internal.h"

ad_closure_def ad_closure_def_default(void)
{
    ad_closure_def d;
    memset(&d, 0, sizeof d);
    d.legs = 3;
    d.footpad_normal = v3(0, 0, 1);
    d.footpad_friction = 0.5;
    d.sides = 8;
    return d;
}

ad_status ad_closure_def_from_probe(const ad_probe *p, ad_closure_def *out)
{
    if (!p || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_closure_def_from_probe: NULL argument");
    ad_probe_parts pt;
    AD_TRY(ad_probe_parts_get(p, &pt));
    ad_closure_def d = ad_closure_def_default();
    d.legs = pt.legs;
    double m;
    AD_TRY(ad_probe_mass_centre(p, &m, &d.com_m));
    for (int k = 0; k < pt.legs; k++) {
        d.anchor_axis[k] = pt.anchor_axis[k];
        /* the resultant of a uniform shear along the embedded length acts at mid-depth */
        d.anchor_point_m[k] = v3_add(pt.anchor_entry_m[k], v3_scale(pt.anchor_axis[k], 0.5 * pt.anchor_depth_m));
        d.footpad_point_m[k] = pt.anchor_entry_m[k];
    }
    *out = d;
    return AD_OK;
}

/* Tangent basis of a contact with normal (or axis) a at arm r from the centre of mass,
 * turning with the contact about the vertical: e1 ⊥ a and ⊥ the radial direction, so that
 * the polygons of a symmetric probe are symmetric too. */
static void basis(ad_vec3 a, ad_vec3 r, ad_vec3 *e1, ad_vec3 *e2)
{
    ad_vec3 rho = v3(r.x, r.y, 0.0);
    ad_vec3 t = v3_cross(a, rho);
    if (v3_norm(t) < 1e-9 * (v3_norm(rho) + 1e-300))
        t = v3_cross(a, fabs(a.x) < 0.9 ? v3(1, 0, 0) : v3(0, 1, 0));
    *e1 = v3_unit(t);
    *e2 = v3_cross(a, *e1);
}

#define MAXNZ 2048

typedef struct lp {
    int ia[MAXNZ + 1], ja[MAXNZ + 1];
    double ar[MAXNZ + 1];
    int nz;
} lp;

static void put(lp *l, int row, int col, double v)
{
    if (v == 0.0 || l->nz >= MAXNZ)
        return;
    l->nz++;
    l->ia[l->nz] = row;
    l->ja[l->nz] = col;
    l->ar[l->nz] = v;
}

/* Columns (1-based): 1 = λ; per contact c: 3 columns (normal/axial, e1, e2). Rows 1–6:
 * equilibrium; then `sides` facet rows per contact. */
static void put_contact(lp *l, int col0, ad_vec3 r, ad_vec3 n, ad_vec3 e1, ad_vec3 e2)
{
    const ad_vec3 dirs[3] = {n, e1, e2};
    for (int j = 0; j < 3; j++) {
        const ad_vec3 f = dirs[j], mo = v3_cross(r, f);
        put(l, 1, col0 + j, f.x);
        put(l, 2, col0 + j, f.y);
        put(l, 3, col0 + j, f.z);
        put(l, 4, col0 + j, mo.x);
        put(l, 5, col0 + j, mo.y);
        put(l, 6, col0 + j, mo.z);
    }
}

ad_status ad_closure_critical(const ad_closure_def *d, ad_vec3 dir, double *out)
{
    if (!d || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_closure_critical: NULL argument");
    if (d->legs < 1 || d->legs > AD_MAX_LEGS)
        return ad_fail(NULL, AD_ERR_INVALID, "closure: legs = %d; must be in 1..%d", d->legs, AD_MAX_LEGS);
    if (d->sides < 3 || d->sides > 64)
        return ad_fail(NULL, AD_ERR_INVALID, "closure: sides = %d; must be in 3..64", d->sides);
    if (!(d->footpad_friction >= 0))
        return ad_fail(NULL, AD_ERR_INVALID, "closure: footpad_friction = %g; must be >= 0",
                       d->footpad_friction);
    for (int k = 0; k < d->legs; k++)
        if (!(d->pullout_N[k] >= 0 && d->push_N[k] >= 0 && d->lateral_N[k] >= 0))
            return ad_fail(NULL, AD_ERR_INVALID, "closure: anchor %d capacities must be >= 0", k);
    if (!(v3_norm(dir) > 0) || !v3_isfinite(dir))
        return ad_fail(NULL, AD_ERR_INVALID, "closure: direction must be finite and non-zero");
    const ad_vec3 u = v3_unit(dir);
    const int m = d->sides, nc = 2 * d->legs;
    const int ncol = 1 + 3 * nc, nrow = 6 + m * nc;
    static lp l; /* large; GLPK itself is not re-entrant across threads either */
    l.nz = 0;
    glp_prob *P = glp_create_prob();
    glp_set_obj_dir(P, GLP_MAX);
    glp_add_rows(P, nrow);
    glp_add_cols(P, ncol);
    /* equilibrium: Σ f_c + λ u = −W; Σ (r_c − com) × f_c = 0 (load and weight at the com) */
    const double rhs[6] = {-d->weight_N.x, -d->weight_N.y, -d->weight_N.z, 0, 0, 0};
    for (int i = 0; i < 6; i++)
        glp_set_row_bnds(P, i + 1, GLP_FX, rhs[i], rhs[i]);
    glp_set_col_bnds(P, 1, GLP_LO, 0.0, 0.0);
    glp_set_obj_coef(P, 1, 1.0);
    put(&l, 1, 1, u.x);
    put(&l, 2, 1, u.y);
    put(&l, 3, 1, u.z);
    const double cs = cos(AD_PI / m); /* inscribed polygon: conservative */
    int row = 7;
    for (int c = 0; c < nc; c++) {
        const int k = c % d->legs, anchor = c < d->legs;
        const int col0 = 2 + 3 * c;
        const ad_vec3 n = anchor ? d->anchor_axis[k] : v3_unit(d->footpad_normal);
        const ad_vec3 r = v3_sub(anchor ? d->anchor_point_m[k] : d->footpad_point_m[k], d->com_m);
        ad_vec3 e1, e2;
        basis(n, r, &e1, &e2);
        put_contact(&l, col0, r, n, e1, e2);
        if (anchor) /* axial: −push (pushing the anchor deeper) … +pull-out */
            glp_set_col_bnds(P, col0, d->push_N[k] > 0 || d->pullout_N[k] > 0 ? GLP_DB : GLP_FX,
                             -d->push_N[k], d->pullout_N[k]);
        else
            glp_set_col_bnds(P, col0, GLP_LO, 0.0, 0.0); /* unilateral */
        glp_set_col_bnds(P, col0 + 1, GLP_FR, 0.0, 0.0);
        glp_set_col_bnds(P, col0 + 2, GLP_FR, 0.0, 0.0);
        for (int j = 0; j < m; j++, row++) {
            const double th = 2 * AD_PI * j / m;
            put(&l, row, col0 + 1, cos(th));
            put(&l, row, col0 + 2, sin(th));
            if (anchor)
                glp_set_row_bnds(P, row, GLP_UP, 0.0, d->lateral_N[k] * cs);
            else { /* |t| ≤ μ N: t·e_θ − μ cos(π/m) N ≤ 0 */
                put(&l, row, col0, -d->footpad_friction * cs);
                glp_set_row_bnds(P, row, GLP_UP, 0.0, 0.0);
            }
        }
    }
    glp_load_matrix(P, l.nz, l.ia, l.ja, l.ar);
    glp_smcp parm;
    glp_init_smcp(&parm);
    parm.msg_lev = GLP_MSG_OFF;
    parm.presolve = GLP_OFF; /* GLPK 5.0's presolver wrongly reports some of these LPs infeasible */
    const int ret = glp_simplex(P, &parm);
    const int status = glp_get_status(P);
    ad_status st = AD_OK;
    if (ret == 0 && status == GLP_OPT)
        *out = glp_get_obj_val(P);
    else if (status == GLP_UNBND || ret == GLP_ENODFS)
        *out = INFINITY;
    else if (status == GLP_NOFEAS || ret == GLP_ENOPFS)
        *out = 0.0;
    else
        st = ad_fail(NULL, AD_ERR_NUMERIC, "closure: GLPK simplex returned %d (status %d)", ret, status);
    glp_delete_prob(P);
    return st;
}
