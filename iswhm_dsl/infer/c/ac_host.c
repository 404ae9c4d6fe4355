/* Upward and downward passes of an arithmetic circuit over flat tables (host back end of iswhm).
 *
 * C99, no heap, no recursion, every loop bounded by the table sizes. The tables are either
 * embedded by the generator (AC_EMBEDDED, with ac_tables.h written before this file) or bound at
 * run time with ac_bind (large circuits). Work buffers come from the caller.
 *
 * Products: the derivative of child j of a product is d[parent] times the product of the other
 * children, formed from a prefix product (scratch buffer) and a running suffix product, so zero
 * children need no division and give exact derivatives.
 */
#include <stdint.h>
#include <stddef.h>

#define AC_IND 0
#define AC_PARAM 1
#define AC_ADD 2
#define AC_MUL 3
#define AC_MAX 4

#ifdef AC_EMBEDDED
static const int64_t n_nodes = AC_N;
static const int64_t root = AC_ROOT;
static const int64_t n_cols = AC_NCOLS;
#define OP ac_op
#define OFF ac_off
#define CH ac_ch
#define IVAR ac_ind_var
#define ISTATE ac_ind_state
#define PVAL ac_param
#define COL ac_col
#else
static int64_t n_nodes, root, n_cols;
static const uint8_t *OP;
static const int64_t *OFF;
static const int32_t *CH;
static const int32_t *IVAR;
static const int32_t *ISTATE;
static const double *PVAL;
static const int64_t *COL;

void ac_bind(int64_t n, int64_t r, int64_t cols, const uint8_t *op, const int64_t *off, const int32_t *ch,
             const int32_t *ivar, const int32_t *istate, const double *pval, const int64_t *col)
{
    n_nodes = n; root = r; n_cols = cols;
    OP = op; OFF = off; CH = ch; IVAR = ivar; ISTATE = istate; PVAL = pval; COL = col;
}
#endif

int64_t ac_nodes(void) { return n_nodes; }

void ac_values(const int32_t *observed, double *val);

/* One case. observed[v] = state index or -1; val, der: n doubles; scratch: max arity doubles.
 * Writes P(e) to *pe and, per (variable, state) column, lambda and df/dlambda. */
void ac_query(const int32_t *observed, double *val, double *der, double *scratch,
              double *pe, double *lam_out, double *der_out)
{
    int64_t i, e, c;
    ac_values(observed, val);
    for (i = 0; i < n_nodes; ++i) der[i] = 0.0;
    der[root] = 1.0;
    for (i = root; i >= 0; --i) {
        const int64_t a = OFF[i], b = OFF[i + 1];
        const double dp = der[i];
        if (dp == 0.0) continue;
        if (OP[i] == AC_ADD) {
            for (e = a; e < b; ++e) der[CH[e]] += dp;
        } else if (OP[i] == AC_MUL) {
            if (b - a == 2) {
                der[CH[a]] += dp * val[CH[a + 1]];
                der[CH[a + 1]] += dp * val[CH[a]];
            } else {
                double p = 1.0;
                for (e = a; e < b; ++e) { scratch[e - a] = p; p *= val[CH[e]]; }
                p = dp;
                for (e = b - 1; e >= a; --e) { der[CH[e]] += scratch[e - a] * p; p *= val[CH[e]]; }
            }
        }
    }
    *pe = val[root];
    for (c = 0; c < n_cols; ++c) { lam_out[c] = val[COL[c]]; der_out[c] = der[COL[c]]; }
}

/* Upward pass only (max-product circuits): node values into val. */
void ac_values(const int32_t *observed, double *val)
{
    int64_t i, e;
    for (i = 0; i < n_nodes; ++i) {
        const int64_t a = OFF[i], b = OFF[i + 1];
        double x;
        switch (OP[i]) {
        case AC_IND: {
            const int32_t s = observed[IVAR[i]];
            val[i] = (s < 0 || s == ISTATE[i]) ? 1.0 : 0.0;
            break;
        }
        case AC_PARAM: val[i] = PVAL[i]; break;
        case AC_ADD:
            x = 0.0;
            for (e = a; e < b; ++e) x += val[CH[e]];
            val[i] = x;
            break;
        case AC_MUL:
            x = 1.0;
            for (e = a; e < b; ++e) x *= val[CH[e]];
            val[i] = x;
            break;
        default:
            x = val[CH[a]];
            for (e = a + 1; e < b; ++e) if (val[CH[e]] > x) x = val[CH[e]];
            val[i] = x;
            break;
        }
    }
}

/* Many cases, AC_B at a time: observed is ncases x nvars (row-major); val, der: n * AC_B doubles,
 * scratch: max arity * AC_B doubles. Outputs: pe[ncases], lam_out and der_out ncases x n_cols. */
void ac_query_batch(const int32_t *observed, int64_t nvars, int64_t ncases, double *val, double *der,
                    double *scratch, double *pe, double *lam_out, double *der_out)
{
    int64_t lo, i, e, c, k;
    for (lo = 0; lo < ncases; lo += AC_B) {
        const int64_t m = (ncases - lo < AC_B) ? ncases - lo : AC_B;
        for (i = 0; i < n_nodes; ++i) {
            const int64_t a = OFF[i], b = OFF[i + 1];
            double *vi = val + i * AC_B;
            switch (OP[i]) {
            case AC_IND:
                for (k = 0; k < AC_B; ++k) {
                    const int32_t s = (k < m) ? observed[(lo + k) * nvars + IVAR[i]] : -1;
                    vi[k] = (s < 0 || s == ISTATE[i]) ? 1.0 : 0.0;
                }
                break;
            case AC_PARAM:
                for (k = 0; k < AC_B; ++k) vi[k] = PVAL[i];
                break;
            case AC_ADD: {
                const double *v0 = val + (int64_t)CH[a] * AC_B;
                for (k = 0; k < AC_B; ++k) vi[k] = v0[k];
                for (e = a + 1; e < b; ++e) {
                    const double *ve = val + (int64_t)CH[e] * AC_B;
                    for (k = 0; k < AC_B; ++k) vi[k] += ve[k];
                }
                break;
            }
            case AC_MUL: {
                const double *v0 = val + (int64_t)CH[a] * AC_B;
                for (k = 0; k < AC_B; ++k) vi[k] = v0[k];
                for (e = a + 1; e < b; ++e) {
                    const double *ve = val + (int64_t)CH[e] * AC_B;
                    for (k = 0; k < AC_B; ++k) vi[k] *= ve[k];
                }
                break;
            }
            default: {
                const double *v0 = val + (int64_t)CH[a] * AC_B;
                for (k = 0; k < AC_B; ++k) vi[k] = v0[k];
                for (e = a + 1; e < b; ++e) {
                    const double *ve = val + (int64_t)CH[e] * AC_B;
                    for (k = 0; k < AC_B; ++k) vi[k] = (ve[k] > vi[k]) ? ve[k] : vi[k];
                }
                break;
            }
            }
            for (k = 0; k < AC_B; ++k) der[i * AC_B + k] = 0.0;
        }
        for (k = 0; k < AC_B; ++k) der[root * AC_B + k] = 1.0;
        for (i = root; i >= 0; --i) {
            const int64_t a = OFF[i], b = OFF[i + 1];
            const double *di = der + i * AC_B;
            if (OP[i] == AC_ADD) {
                for (e = a; e < b; ++e) {
                    double *dc = der + (int64_t)CH[e] * AC_B;
                    for (k = 0; k < AC_B; ++k) dc[k] += di[k];
                }
            } else if (OP[i] == AC_MUL) {
                if (b - a == 2) {
                    double *d0 = der + (int64_t)CH[a] * AC_B, *d1 = der + (int64_t)CH[a + 1] * AC_B;
                    const double *v0 = val + (int64_t)CH[a] * AC_B, *v1 = val + (int64_t)CH[a + 1] * AC_B;
                    for (k = 0; k < AC_B; ++k) { d0[k] += di[k] * v1[k]; d1[k] += di[k] * v0[k]; }
                } else {
                    double *suf = scratch;                 /* first AC_B doubles: running suffix */
                    for (k = 0; k < AC_B; ++k) scratch[AC_B + k] = 1.0;
                    for (e = a; e < b - 1; ++e) {           /* prefix products, one row per child */
                        const double *ve = val + (int64_t)CH[e] * AC_B;
                        double *pn = scratch + (e - a + 2) * AC_B, *pp = pn - AC_B;
                        for (k = 0; k < AC_B; ++k) pn[k] = pp[k] * ve[k];
                    }
                    for (k = 0; k < AC_B; ++k) suf[k] = di[k];
                    for (e = b - 1; e >= a; --e) {
                        double *dc = der + (int64_t)CH[e] * AC_B;
                        const double *ve = val + (int64_t)CH[e] * AC_B;
                        const double *pr = scratch + (e - a + 1) * AC_B;
                        for (k = 0; k < AC_B; ++k) { dc[k] += pr[k] * suf[k]; suf[k] *= ve[k]; }
                    }
                }
            }
        }
        for (k = 0; k < m; ++k) {
            pe[lo + k] = val[root * AC_B + k];
            for (c = 0; c < n_cols; ++c) {
                lam_out[(lo + k) * n_cols + c] = val[COL[c] * AC_B + k];
                der_out[(lo + k) * n_cols + c] = der[COL[c] * AC_B + k];
            }
        }
    }
}
