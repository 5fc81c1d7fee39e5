/* MUMPS (Debian's sequential dmumps_c) called as Ipopt 3.11's
 * IpMumpsSolverInterface calls it: symmetric indefinite (SYM 2), host
 * working (PAR 1), no output, ICNTL(6) permuting scaling, ICNTL(7) ordering,
 * ICNTL(8) scaling, ICNTL(10) 0 (no iterative refinement inside MUMPS),
 * ICNTL(13) 1, ICNTL(14) memory percent, CNTL(1) pivot tolerance; analysis
 * (JOB 1) once, then factorization (JOB 2, the memory percent doubled on
 * INFO(1) -8 or -9 as Ipopt does) and solve (JOB 3, one right-hand side). */
#include <stdlib.h>
#include "dmumps_c.h"

#define USE_COMM_WORLD -987654

typedef struct {
    DMUMPS_STRUC_C id;
} kkt_mumps;

void *kkt_mumps_new(int n, long long nnz, int *irn, int *jcn, double *a, int permuting_scaling,
                    int pivot_order, int scaling, int mem_percent, double pivtol, int *info) {
    kkt_mumps *m = calloc(1, sizeof *m);
    if (!m) {
        *info = -1000;
        return 0;
    }
    DMUMPS_STRUC_C *id = &m->id;
    id->job = -1;
    id->par = 1;
    id->sym = 2;
    id->comm_fortran = USE_COMM_WORLD;
    dmumps_c(id);
    if (id->info[0] < 0) {
        *info = id->info[0];
        free(m);
        return 0;
    }
    id->icntl[0] = -1;
    id->icntl[1] = -1;
    id->icntl[2] = -1;
    id->icntl[3] = 0;
    id->icntl[5] = permuting_scaling;
    id->icntl[6] = pivot_order;
    id->icntl[7] = scaling;
    id->icntl[9] = 0;
    id->icntl[12] = 1;
    id->icntl[13] = mem_percent;
    id->cntl[0] = pivtol;
    id->n = n;
    id->nnz = nnz;
    id->irn = irn;
    id->jcn = jcn;
    id->a = a;
    id->job = 1;
    dmumps_c(id);
    *info = id->info[0];
    return m;
}

/* Numerical factorization of the values a (same structure); *neg gets
 * INFOG(12), the negative pivots. Returns INFO(1). */
int kkt_mumps_factor(void *p, double *a, int *neg) {
    DMUMPS_STRUC_C *id = &((kkt_mumps *)p)->id;
    id->a = a;
    for (int attempt = 0; attempt < 8; attempt++) {
        id->job = 2;
        dmumps_c(id);
        if (id->info[0] != -8 && id->info[0] != -9)
            break;
        id->icntl[13] *= 2;
    }
    *neg = id->infog[11];
    return id->info[0];
}

/* Solves in place with the last factorization. Returns INFO(1). */
int kkt_mumps_solve(void *p, double *rhs) {
    DMUMPS_STRUC_C *id = &((kkt_mumps *)p)->id;
    id->rhs = rhs;
    id->nrhs = 1;
    id->lrhs = id->n;
    id->job = 3;
    dmumps_c(id);
    return id->info[0];
}

/* Estimated and actual flops of the last factorization (RINFOG(1), RINFOG(3)). */
void kkt_mumps_flops(void *p, double *estimated, double *actual) {
    DMUMPS_STRUC_C *id = &((kkt_mumps *)p)->id;
    *estimated = id->rinfog[0];
    *actual = id->rinfog[2];
}

void kkt_mumps_free(void *p) {
    if (!p)
        return;
    DMUMPS_STRUC_C *id = &((kkt_mumps *)p)->id;
    id->job = -2;
    dmumps_c(id);
    free(p);
}
