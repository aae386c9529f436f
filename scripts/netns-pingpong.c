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
#include <mpi.h>
#include <stdio.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The process-manager half of MPI_Finalize without the network teardown, as ptlab's
 * `Mpi::finish` does on MPICH's ch4:ucx device (src/sched/mpi/mod.rs): MPICH 4.0.2's UCX
 * finalize can deadlock across hosts (endpoint flushes that need the peer's progress while
 * the peer waits in the PMI barrier; UCX #8738 / Open MPI #11087), seen here as a ping-pong
 * that printed its result and then hung until the test's timeout. After the barrier every
 * message has been received, so the rank tells Hydra it finalised (PMI-1 `cmd=finalize` on
 * PMI_FD, answered by `cmd=finalize_ack`) and exits. */
static int pmi_finalize(void) {
    const char *fd_s = getenv("PMI_FD");
    if (!fd_s) return 0;
    int fd = atoi(fd_s);
    const char msg[] = "cmd=finalize\n";
    size_t sent = 0;
    while (sent < sizeof msg - 1) {
        ssize_t n = write(fd, msg + sent, sizeof msg - 1 - sent);
        if (n <= 0) return 0;
        sent += (size_t)n;
    }
    char buf[256];
    size_t got = 0;
    while (got < sizeof buf - 1) {
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, 10000) != 1) return 0;
        ssize_t n = read(fd, buf + got, sizeof buf - 1 - got);
        if (n <= 0) return 0;
        got += (size_t)n;
        buf[got] = 0;
        if (strchr(buf, '\n')) break;
    }
    return strstr(buf, "finalize_ack") != NULL;
}

static int finalize_deadlocks(void) {
    char v[MPI_MAX_LIBRARY_VERSION_STRING];
    int len = 0;
    MPI_Get_library_version(v, &len);
    return strstr(v, "ch4:ucx") != NULL;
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
