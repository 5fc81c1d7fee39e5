/* An LD_PRELOAD shim around MUMPS (dmumps_c) for looking inside Ipopt's
 * linear algebra (issue 9):
 *
 *   gcc -O2 -shared -fPIC -I/usr/include/mumps_seq -o mumps_shim.so tools/kkt/mumps_shim.c -ldl
 *   LD_PRELOAD=$PWD/mumps_shim.so colloc run problems/davy_audu_1987.json -q --out out
 *
 * On exit it prints the number and total time of the numerical
 * factorizations and of the solves. With MUMPS_SHIM_INERTIA=1 it prints,
 * for each factorization, its number, the negative pivots MUMPS counted
 * (INFOG(12); Ipopt wants exactly the number of constraints) and the
 * order of the matrix. With MUMPS_SHIM_STATS=1 it prints, for each
 * factorization, its wall time, MUMPS's estimated and actual flops
 * (RINFOG(1), RINFOG(3)), the entries in the factors, estimated and actual
 * (INFOG(20), INFOG(29)), the largest front (INFOG(11)) and the
 * scaling, ordering and permutation controls in force. With
 * MUMPS_SHIM_ICNTL="12=2,6=0" it sets those ICNTL entries (1-based, as in
 * MUMPS's manual) before every call, over Ipopt's choices: for measuring
 * what Ipopt's options do not reach. MUMPS_SHIM_KEEP="1=6" does the same
 * for MUMPS's internal KEEP array (KEEP(1): the node amalgamation, default
 * 5), and MUMPS_SHIM_NODES=1 prints the number of nodes of the elimination
 * tree after the analysis (INFOG(6)). With MUMPS_SHIM_DUMP=K (or a comma-separated
 * list, "3,20,41") it writes factorization K's matrix (Ipopt's augmented KKT system, lower triangle, 1-based
 * coordinates) to kkt_K.txt: a line "n nnz sym", then "row col value".
 * tools/kkt/reduced_hessian.py reads that file. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "dmumps_c.h"

static void (*real_dmumps_c)(DMUMPS_STRUC_C *) = 0;
static double t_fact = 0, t_solve = 0;
static int n_fact = 0, n_solve = 0;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void report(void) {
    fprintf(stderr, "mumps-shim: %d factorizations %.3f s, %d solves %.3f s\n", n_fact, t_fact,
            n_solve, t_solve);
}

/* Whether k is in the comma-separated list s. */
static int listed(const char *s, int k) {
    for (const char *p = s; p && *p; p = strchr(p, ',') ? strchr(p, ',') + 1 : 0)
        if (atoi(p) == k)
            return 1;
    return 0;
}

static void dump(DMUMPS_STRUC_C *id, int k) {
    char name[64];
    snprintf(name, sizeof name, "kkt_%d.txt", k);
    FILE *f = fopen(name, "w");
    if (!f) {
        perror(name);
        return;
    }
    long nz = id->nnz ? (long)id->nnz : (long)id->nz;
    fprintf(f, "%d %ld %d\n", id->n, nz, id->sym);
    for (long i = 0; i < nz; i++)
        fprintf(f, "%d %d %.17g\n", id->irn[i], id->jcn[i], id->a[i]);
    fclose(f);
}

void dmumps_c(DMUMPS_STRUC_C *id) {
    if (!real_dmumps_c) {
        real_dmumps_c = (void (*)(DMUMPS_STRUC_C *))dlsym(RTLD_NEXT, "dmumps_c");
        atexit(report);
    }
    int job = id->job, k = n_fact;
    int factorizes = job == 2 || job == 4 || job == 5 || job == 6;
    const char *d = getenv("MUMPS_SHIM_DUMP");
    if (factorizes && d && listed(d, k))
        dump(id, k);
    const char *ic = getenv("MUMPS_SHIM_ICNTL");
    if (ic && job != -1 && job != -2) {
        char buf[256];
        strncpy(buf, ic, sizeof buf - 1);
        buf[sizeof buf - 1] = 0;
        for (char *tok = strtok(buf, ","); tok; tok = strtok(0, ",")) {
            int a, b;
            if (sscanf(tok, "%d=%d", &a, &b) == 2 && a >= 1 && a <= 60)
                id->icntl[a - 1] = b;
        }
    }
    const char *kp = getenv("MUMPS_SHIM_KEEP");
    if (kp && job != -1 && job != -2) {
        char buf[256];
        strncpy(buf, kp, sizeof buf - 1);
        buf[sizeof buf - 1] = 0;
        for (char *tok = strtok(buf, ","); tok; tok = strtok(0, ",")) {
            int a, b;
            if (sscanf(tok, "%d=%d", &a, &b) == 2 && a >= 1 && a <= 500)
                id->keep[a - 1] = b;
        }
    }
    double t = now();
    real_dmumps_c(id);
    if (getenv("MUMPS_SHIM_NODES") && (job == 1 || job == 4 || job == 6))
        fprintf(stderr, "mumps-shim: analysis: %d tree nodes (INFOG(6)), KEEP(1) %d\n",
                id->infog[5], id->keep[0]);
    double dt = now() - t;
    if (factorizes) {
        n_fact++;
        t_fact += dt;
        if (getenv("MUMPS_SHIM_STATS"))
            fprintf(stderr,
                    "mumps-shim: factorization %d %.4f s flops %.4g estimated %.4g actual, factor "
                    "entries %d estimated %lld actual, largest front %d, ICNTL(6) %d ICNTL(7) %d "
                    "ICNTL(8) %d ICNTL(12) %d\n",
                    k, dt, id->rinfog[0], id->rinfog[2], id->infog[19], (long long)id->infog[28],
                    id->infog[10], id->icntl[5], id->icntl[6], id->icntl[7], id->icntl[11]);
        if (getenv("MUMPS_SHIM_INERTIA"))
            fprintf(stderr, "mumps-shim: factorization %d negative %d order %d\n", k, id->infog[11],
                    id->n);
    }
    if (job == 3) {
        n_solve++;
        t_solve += dt;
    }
}
