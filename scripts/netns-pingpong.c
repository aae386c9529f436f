/* MPI ping-pong between ranks 0 and 1: the link's small-message latency as MPI sees it
 * (`half_rtt_s`: half the 10th-percentile round trip of an 8-byte message), which the
 * `scaling` experiment's netns profile gives the simulator as α; `half_rtt_median_s` is
 * printed beside it. A low quantile, not the median, because MPICH's ranks busy-poll: on
 * 2 shared cores a rank that a relay wake-up or another process pushed off its core waits
 * for the scheduler's next tick (4 ms at HZ = 250), so under load the median round trip
 * over a relayed `delay 200us` link measured 16 ms while the 10th percentile stayed at
 * 0.48 ms (docs/mpi.md); other processes only add time (the experiments' convention, as
 * best-of-repeats), and what they add is the CPU's, not the link's. MPICH 4.0.2's ch4:ucx can hang in MPI_Finalize across
 * emulated hosts (docs/mpi.md), so on that device it ends as ptlab's ranks do (below).
 *   mpicc.mpich -O2 -o pingpong scripts/netns-pingpong.c
 *   scripts/netns-cluster run -- -n 2 ./pingpong      # prints `half_rtt_s S`          */
#include <stdio.h>
#include "netns-mpi.h"

int main(int argc, char **argv) {
    enum { WARM = 200, N = 2000 };
    static double rtt[N];
    long word = 0;
    int rank;
    MPI_Init(&argc, &argv);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    for (int i = 0; i < WARM + N; i++) {
        double t = MPI_Wtime();
        if (rank == 0) {
            MPI_Send(&word, 1, MPI_LONG, 1, 0, MPI_COMM_WORLD);
            MPI_Recv(&word, 1, MPI_LONG, 1, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        } else if (rank == 1) {
            MPI_Recv(&word, 1, MPI_LONG, 0, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            MPI_Send(&word, 1, MPI_LONG, 0, 0, MPI_COMM_WORLD);
        }
        if (i >= WARM) rtt[i - WARM] = MPI_Wtime() - t;
    }
    if (rank == 0) {
        qsort(rtt, N, sizeof rtt[0], cmp);
        printf("half_rtt_s %.9e\n", rtt[N / 10] / 2);
        printf("half_rtt_median_s %.9e\n", rtt[N / 2] / 2);
        fflush(stdout);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    if (finalize_deadlocks()) {
        fflush(stdout);
        fflush(stderr);
        pmi_finalize();
        _exit(0);
    }
    MPI_Finalize();
    return 0;
}
