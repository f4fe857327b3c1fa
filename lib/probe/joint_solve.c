/* The joint system (J M⁻¹ Jᵀ + Γ) λ = b solved with CHOLMOD — the only file of lib/ that
 * includes cholmod.h. One cholmod_common per probe; the sparsity pattern (rows i, j couple
 * when their joints share a body) is fixed once the probe is stepped, so it is analysed once
 * (simplicial factor in the natural order, the rows as the joints were added: with a
 * fill-reducing permutation CHOLMOD copies the permuted matrix on every factorisation, and
 * probe systems are small and tree-like) and only factorised numerically per call. Every CHOLMOD
 * call is followed by a check of common->status (CHOLMOD_NOT_POSDEF is only a warning for
 * CHOLMOD; here it is an error: redundant or conflicting rigid joints). docs/probe.md §5. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cholmod.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_vector.h>

#include "probe/probe_internal.h"

typedef struct solver {
    cholmod_common c;
    int started;
    int n;
    cholmod_sparse *A;   /* upper triangle (stype = 1), pattern fixed */
    cholmod_factor *L;
    cholmod_dense *B, *X, *Y, *E;
} solver;

void ad_joint_solver_free(void *opaque)
{
    solver *s = opaque;
    if (!s)
        return;
    if (s->started) {
        cholmod_free_sparse(&s->A, &s->c);
        cholmod_free_factor(&s->L, &s->c);
        cholmod_free_dense(&s->B, &s->c);
        cholmod_free_dense(&s->X, &s->c);
        cholmod_free_dense(&s->Y, &s->c);
        cholmod_free_dense(&s->E, &s->c);
        cholmod_finish(&s->c);
    }
    free(s);
}

static ad_status chol_fail(ad_probe *p, const solver *s, const char *what)
{
    return ad_fail(&p->err, AD_ERR_NUMERIC, "probe: CHOLMOD %s failed (status %d)", what,
                   s->c.status);
}

static int shares_body(const ad_row *a, const ad_row *b)
{
    return a->ba == b->ba || a->ba == b->bb || (a->bb >= 0 && (a->bb == b->ba || a->bb == b->bb));
}

/* Pattern of the upper triangle, allocation of the workspace and the symbolic analysis. */
static ad_status solver_setup(ad_probe *p)
{
    solver *s = calloc(1, sizeof *s);
    if (!s)
        return ad_fail(&p->err, AD_ERR_NOMEM, "probe: no memory for the joint solver");
    p->solver = s;
    const int n = p->n_rows;
    s->n = n;
    cholmod_start(&s->c);
    s->started = 1;
    if (s->c.status != CHOLMOD_OK)
        return chol_fail(p, s, "start");
    s->c.print = 0;
    s->c.error_handler = NULL;
    s->c.nmethods = 1;
    s->c.method[0].ordering = CHOLMOD_NATURAL; /* no permuted copy of A per factorisation */
    s->c.postorder = 0;
    s->c.supernodal = CHOLMOD_SIMPLICIAL;
    size_t nnz = 0;
    for (int j = 0; j < n; j++)
        for (int i = 0; i <= j; i++)
            nnz += (size_t)shares_body(&p->row[i], &p->row[j]);
    s->A = cholmod_allocate_sparse((size_t)n, (size_t)n, nnz, 1, 1, 1, CHOLMOD_REAL, &s->c);
    if (s->c.status != CHOLMOD_OK || !s->A)
        return chol_fail(p, s, "allocate_sparse");
    int *ap = s->A->p, *ai = s->A->i;
    size_t k = 0;
    for (int j = 0; j < n; j++) {
        ap[j] = (int)k;
        for (int i = 0; i <= j; i++)
            if (shares_body(&p->row[i], &p->row[j]))
                ai[k++] = i;
    }
    ap[n] = (int)k;
    memset(s->A->x, 0, nnz * sizeof(double));
    s->L = cholmod_analyze(s->A, &s->c);
    if (s->c.status != CHOLMOD_OK || !s->L)
        return chol_fail(p, s, "analyze");
    s->B = cholmod_zeros((size_t)n, 1, CHOLMOD_REAL, &s->c);
    if (s->c.status != CHOLMOD_OK || !s->B)
        return chol_fail(p, s, "zeros");
    return AD_OK;
}

static double body_dot(const double *j, const double *w)
{
    return j[0] * w[0] + j[1] * w[1] + j[2] * w[2] + j[3] * w[3] + j[4] * w[4] + j[5] * w[5];
}

/* A_ij = Σ over the bodies rows i and j share of J_i M⁻¹ J_jᵀ, + γ_i on the diagonal. */
static double entry(const ad_row *ri, const ad_row *rj)
{
    double v = 0;
    if (ri->ba == rj->ba)
        v += body_dot(ri->ja, rj->wa);
    if (ri->ba == rj->bb)
        v += body_dot(ri->ja, rj->wb);
    if (ri->bb >= 0 && ri->bb == rj->ba)
        v += body_dot(ri->jb, rj->wa);
    if (ri->bb >= 0 && ri->bb == rj->bb)
        v += body_dot(ri->jb, rj->wb);
    return v;
}

ad_status ad_joint_factor(ad_probe *p)
{
    if (!p->solver)
        AD_TRY(solver_setup(p));
    solver *s = p->solver;
    const int *ap = s->A->p, *ai = s->A->i;
    double *ax = s->A->x;
    for (int j = 0; j < s->n; j++)
        for (int k = ap[j]; k < ap[j + 1]; k++) {
            int i = ai[k];
            ax[k] = entry(&p->row[i], &p->row[j]) + (i == j ? p->row[i].gamma : 0.0);
        }
    int ok = cholmod_factorize(s->A, s->L, &s->c);
    if (s->c.status == CHOLMOD_NOT_POSDEF)
        return ad_fail(&p->err, AD_ERR_NUMERIC,
                       "probe: joint system not positive definite (row %d of %d, joint %d): "
                       "redundant or conflicting rigid joints", (int)s->L->minor, s->n,
                       (int)s->L->minor < s->n ? p->row[s->L->minor].joint : -1);
    if (!ok || s->c.status != CHOLMOD_OK)
        return chol_fail(p, s, "factorize");
    return AD_OK;
}

ad_status ad_joint_solve(ad_probe *p, double *out)
{
    solver *s = p->solver;
    double *b = s->B->x;
    for (int i = 0; i < s->n; i++)
        b[i] = p->row[i].rhs;
    int ok = cholmod_solve2(CHOLMOD_A, s->L, s->B, NULL, &s->X, NULL, &s->Y, &s->E, &s->c);
    if (!ok || s->c.status != CHOLMOD_OK || !s->X)
        return chol_fail(p, s, "solve2");
    memcpy(out, s->X->x, (size_t)s->n * sizeof(double));
    return AD_OK;
}

/* Test hook: the same system solved densely with GSL's Cholesky. */
ad_status ad_probe_solve_check(ad_probe *p, double dt, double *max_rel_diff)
{
    if (!p || !max_rel_diff)
        return AD_ERR_NULL;
    if (!(dt > 0))
        return ad_fail(&p->err, AD_ERR_INVALID, "probe: solve_check dt = %g s; must be > 0", dt);
    *max_rel_diff = 0;
    const int n = p->n_rows;
    if (n == 0)
        return AD_OK;
    ad_rows_build(p);
    ad_rows_soft(p, dt, dt);
    for (int i = 0; i < n; i++) {
        ad_row *r = &p->row[i];
        const ad_rbody *a = &p->body[r->ba];
        ad_vec3 wa = ad_rbody_omega(a);
        double u = r->ja[0] * a->v.x + r->ja[1] * a->v.y + r->ja[2] * a->v.z + r->ja[3] * wa.x +
                   r->ja[4] * wa.y + r->ja[5] * wa.z;
        if (r->bb >= 0) {
            const ad_rbody *b = &p->body[r->bb];
            ad_vec3 wb = ad_rbody_omega(b);
            u += r->jb[0] * b->v.x + r->jb[1] * b->v.y + r->jb[2] * b->v.z + r->jb[3] * wb.x +
                 r->jb[4] * wb.y + r->jb[5] * wb.z;
        }
        r->rhs = -(u + r->bias) + 1e-3 * (double)(i % 7 - 3); /* any right-hand side */
    }
    AD_TRY(ad_joint_factor(p));
    double *x = malloc((size_t)n * sizeof *x);
    gsl_matrix *m = gsl_matrix_calloc((size_t)n, (size_t)n);
    gsl_vector *b = gsl_vector_alloc((size_t)n), *xd = gsl_vector_alloc((size_t)n);
    ad_status st = AD_OK;
    if (!x || !m || !b || !xd) {
        st = ad_fail(&p->err, AD_ERR_NOMEM, "probe: no memory for solve_check");
        goto done;
    }
    if ((st = ad_joint_solve(p, x)) != AD_OK)
        goto done;
    const solver *s = p->solver;
    const int *ap = s->A->p, *ai = s->A->i;
    const double *ax = s->A->x;
    for (int j = 0; j < n; j++)
        for (int k = ap[j]; k < ap[j + 1]; k++) {
            gsl_matrix_set(m, (size_t)ai[k], (size_t)j, ax[k]);
            gsl_matrix_set(m, (size_t)j, (size_t)ai[k], ax[k]);
        }
    for (int i = 0; i < n; i++)
        gsl_vector_set(b, (size_t)i, p->row[i].rhs);
    /* positive definite: CHOLMOD has just factorised it */
    if (gsl_linalg_cholesky_decomp1(m) || gsl_linalg_cholesky_solve(m, b, xd)) {
        st = ad_fail(&p->err, AD_ERR_NUMERIC, "probe: GSL dense Cholesky failed");
        goto done;
    }
    double dmax = 0, xmax = 0;
    for (int i = 0; i < n; i++) {
        double xi = gsl_vector_get(xd, (size_t)i);
        dmax = fmax(dmax, fabs(x[i] - xi));
        xmax = fmax(xmax, fabs(xi));
    }
    *max_rel_diff = xmax > 0 ? dmax / xmax : dmax;
done:
    free(x);
    gsl_matrix_free(m);
    gsl_vector_free(b);
    gsl_vector_free(xd);
    return st;
}
