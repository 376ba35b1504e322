/* Reads n, nrows, the subset's rows and J (nrows x n) from stdin; prints F, then W (nrows x n)
 * and the partial-pivoting det of the same rows, as %a (exact): the chain path's indicator
 * functions of the runtime on their own (tests/test_chain_runtime.py). */
#define MRP_CHAIN_INDICATORS 1
#include "mrp_runtime.c"

#include <stdio.h>

#define MAXN 12

int main(void)
{
    int n, nrows, i, rows[MAXN], iwork[2 * MAXN];
    double J[MAXN * MAXN * 2], W[MAXN * MAXN * 2], work[4 * MAXN * MAXN], F, D;
    while (scanf("%d %d", &n, &nrows) == 2) {
        if (n < 1 || n > MAXN || nrows < n || nrows > 2 * MAXN) return 2;
        for (i = 0; i < n; ++i)
            if (scanf("%d", &rows[i]) != 1) return 2;
        for (i = 0; i < nrows * n; ++i)
            if (scanf("%lf", &J[i]) != 1) return 2;
        F = mrp_subset_det_weights(n, nrows, rows, J, W, work, iwork);
        D = mrp_subset_det(n, rows, J, work);
        printf("%a", F);
        for (i = 0; i < nrows * n; ++i) printf(" %a", W[i]);
        printf(" %a\n", D);
    }
    return 0;
}
