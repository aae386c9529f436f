/* The protocol's message shapes across emulated hosts (docs/mpi.md, "Why the delayed links
 * were slow"): rank 1 "renders" (spins or sleeps GAP_US), sends SIZE bytes to rank 0 (a
 * result), rank 0 answers with 8 bytes (the next job); rank 1 times send → reply and
 * prints quartiles, to hold against 2α + n/β (a rendezvous would add 2α at its threshold).
 *   mpicc.mpich -O2 -o probe scripts/netns-probe.c
 *   scripts/netns-cluster run -- -n 2 ./probe SIZE GAP_US N spin|sleep [ss]
 * (`ss`: print rank 1's TCP sockets, `ss -tin`, at the end). Ends with PMI finalize, as
 * scripts/netns-pingpong.c does on ch4:ucx.                                             */
#include <stdio.h>
#include <time.h>
#include "netns-mpi.h"

int main(int argc, char **argv) {
    int rank;
    MPI_Init(&argc, &argv);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    long size = atol(argv[1]);
    double gap = atof(argv[2]) * 1e-6;
    int n = atoi(argv[3]);
    int spin = strcmp(argv[4], "spin") == 0;
    int ss = argc > 5;
    char *buf = calloc(size + 8, 1);
    double *t = calloc(n, sizeof(double));
    long word = 0;
    for (int i = 0; i < n + 5; i++) {
        if (rank == 1) {
            double g0 = MPI_Wtime();
            if (spin) {
                volatile double x = 0;
                while (MPI_Wtime() - g0 < gap) x += 1;
            } else if (gap > 0) {
                struct timespec ts = {(time_t)gap, (long)((gap - (time_t)gap) * 1e9)};
                nanosleep(&ts, NULL);
            }
            double t0 = MPI_Wtime();
            MPI_Send(buf, size, MPI_BYTE, 0, 0, MPI_COMM_WORLD);
            MPI_Recv(&word, 1, MPI_LONG, 0, 1, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            if (i >= 5) t[i - 5] = MPI_Wtime() - t0;
        } else if (rank == 0) {
            MPI_Recv(buf, size, MPI_BYTE, 1, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            MPI_Send(&word, 1, MPI_LONG, 1, 1, MPI_COMM_WORLD);
        }
    }
    if (rank == 1) {
        qsort(t, n, sizeof t[0], cmp);
        printf("size %ld gap_us %.0f %s n %d: p25 %.1f p50 %.1f p75 %.1f p90 %.1f us\n", size,
               gap * 1e6, spin ? "spin" : "sleep", n, t[n / 4] * 1e6, t[n / 2] * 1e6,
               t[3 * n / 4] * 1e6, t[9 * n / 10] * 1e6);
        fflush(stdout);
        if (ss) {
            int rc = system("ss -tin state established | head -20");
            (void)rc;
        }
    }
    MPI_Barrier(MPI_COMM_WORLD);
    fflush(stdout);
    pmi_finalize();
    _exit(0);
}
