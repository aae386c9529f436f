/* What the two MPI probes of the emulated cluster share (scripts/netns-pingpong.c,
 * scripts/netns-probe.c): sorting timings for quantiles, and ending a rank without
 * MPICH's ch4:ucx network teardown. */
#ifndef PTLAB_NETNS_MPI_H
#define PTLAB_NETNS_MPI_H
#include <mpi.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static inline int cmp(const void *a, const void *b) {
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
static inline int pmi_finalize(void) {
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

static inline int finalize_deadlocks(void) {
    char v[MPI_MAX_LIBRARY_VERSION_STRING];
    int len = 0;
    MPI_Get_library_version(v, &len);
    return strstr(v, "ch4:ucx") != NULL;
}

#endif
