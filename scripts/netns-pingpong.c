/* MPI ping-pong between ranks 0 and 1: the link's small-message latency as MPI sees it
 * (half the median round trip of an 8-byte message), which the `scaling` experiment's netns
 * profile gives the simulator as α. Small messages only: MPICH 4.0.2's ch4:ucx can hang in
 * MPI_Finalize after large transfers across emulated hosts (docs/mpi.md).
 *   mpicc.mpich -O2 -o pingpong scripts/netns-pingpong.c
 *   scripts/netns-cluster run -- -n 2 ./pingpong      # prints `half_rtt_s S`          */
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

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
        printf("half_rtt_s %.9e\n", rtt[N / 2] / 2);
        fflush(stdout);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    MPI_Finalize();
    return 0;
}
