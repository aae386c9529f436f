/* A link with a fixed one-way delay, for kernels without sch_netem (scripts/netns-cluster).
 *
 * netem's `delay D` holds every packet a host sends for D before it goes on the wire. Without
 * netem this relay is the wire: the host's `eth0` is a TAP device whose frames the relay reads
 * (after the host's own egress qdisc, tbf for `rate R`, so the order is netem's: shaped, then
 * delayed), queues with their arrival time, and writes to a second TAP on the ctl namespace's
 * bridge once `D` has passed; frames from the bridge go to the host at once. So host-to-host
 * one way is D and a round trip 2·D, as with netem on every host's egress.
 *
 *   netns-relay DELAY_NS HOST_NETNS_PATH HOST_DEV CTL_NETNS_PATH CTL_DEV
 *
 * creates both TAPs (they vanish when the relay exits), prints its pid on stdout once they
 * exist, and keeps running in the background inside the ctl namespace (so that
 * `netns-cluster down`, which kills what runs in the cluster's namespaces, ends it).
 *
 * The TAPs carry a virtio-net header (IFF_VNET_HDR with checksum and TSO offloads, as QEMU
 * uses them): TCP hands the relay up to 64 KiB segments instead of 1514-byte frames, so one
 * read and one write move a whole segment and the relay keeps up with 10 Gbit/s links; the
 * header is passed through unchanged. Timers are precise to the kernel's hrtimers
 * (timer slack set to 1 ns).
 *
 * The relay runs SCHED_FIFO (real-time priority RELAY_PRIO, when the caller may set it;
 * otherwise it warns and runs as an ordinary process): it is the wire, and a wire does not
 * wait for a CPU behind the hosts' own processes. As an ordinary process on 2 shared cores
 * it did: MPI ranks busy-poll (MPICH ch4:ucx) and render threads run flat out, so every
 * frame waited for the relay's turn on a core — up to several of the kernel's 4 ms ticks
 * (HZ = 250) per message, against a configured D of 50–200 µs — and blocking-rounds runs
 * on `delay 200us rate 1gbit` lost 50–140 ms per 15 rounds between jobs where α–β predicts
 * ≈ 16 ms (docs/mpi.md, "Why the delayed links were slow"). The wake-up latency of a shared
 * machine still adds to D, which is why netns-cluster's users measure the delay
 * (scripts/netns-pingpong.c) instead of trusting the nominal one.                        */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/if.h>
#include <linux/if_tun.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

enum { QUEUE = 8192, FRAME = 65536 + 64, RELAY_PRIO = 50 };

static void die(const char *what) {
    fprintf(stderr, "netns-relay: %s: %s\n", what, strerror(errno));
    exit(1);
}

static int64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

/* A TAP device `dev` in the network namespace at `netns`. */
static int tap_in(const char *netns, const char *dev) {
    int ns = open(netns, O_RDONLY | O_CLOEXEC);
    if (ns < 0) die(netns);
    if (setns(ns, CLONE_NEWNET) < 0) die("setns");
    close(ns);
    int fd = open("/dev/net/tun", O_RDWR | O_CLOEXEC);
    if (fd < 0) die("/dev/net/tun");
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    ifr.ifr_flags = IFF_TAP | IFF_NO_PI | IFF_VNET_HDR;
    snprintf(ifr.ifr_name, IFNAMSIZ, "%s", dev);
    if (ioctl(fd, TUNSETIFF, &ifr) < 0) die("TUNSETIFF");
    if (ioctl(fd, TUNSETOFFLOAD, TUN_F_CSUM | TUN_F_TSO4 | TUN_F_TSO6) < 0) die("TUNSETOFFLOAD");
    return fd;
}

struct frame {
    int64_t due;
    ssize_t len;
    char *data;
};

int main(int argc, char **argv) {
    if (argc != 6) {
        fprintf(stderr, "usage: netns-relay DELAY_NS HOST_NETNS HOST_DEV CTL_NETNS CTL_DEV\n");
        return 2;
    }
    char *end;
    long long delay = strtoll(argv[1], &end, 10);
    if (*end || delay < 0) {
        fprintf(stderr, "netns-relay: DELAY_NS `%s` is not a non-negative integer\n", argv[1]);
        return 2;
    }
    int host = tap_in(argv[2], argv[3]);
    int ctl = tap_in(argv[4], argv[5]); /* stays in the ctl namespace from here on */
    prctl(PR_SET_TIMERSLACK, 1UL);
    /* Real-time before the fork, so the relay (the child) inherits it; a refusal (no
     * CAP_SYS_NICE, or an RT budget of 0 in a cgroup) is said here, while stderr is open. */
    struct sched_param sp = {.sched_priority = RELAY_PRIO};
    if (sched_setscheduler(0, SCHED_FIFO, &sp) < 0)
        fprintf(stderr, "netns-relay: warning: SCHED_FIFO refused (%s); the relay competes "
                        "with the hosts' processes for a CPU and adds their wait to the delay\n",
                strerror(errno));
    pid_t pid = fork();
    if (pid < 0) die("fork");
    if (pid > 0) {
        printf("%d\n", (int)pid);
        return 0;
    }
    setsid();
    int devnull = open("/dev/null", O_RDWR);
    if (devnull >= 0) {
        dup2(devnull, 0);
        dup2(devnull, 1);
        dup2(devnull, 2);
    }
    signal(SIGPIPE, SIG_IGN);
    static struct frame q[QUEUE];
    size_t head = 0, count = 0;
    static char buf[FRAME];
    for (;;) {
        /* Release what is due, then sleep until the next frame is due or one arrives. */
        int64_t t = now_ns();
        while (count > 0 && q[head].due <= t) {
            if (write(ctl, q[head].data, q[head].len) < 0 && errno != EIO) die("write (bridge)");
            free(q[head].data);
            head = (head + 1) % QUEUE;
            count--;
        }
        struct pollfd p[2] = {{ctl, POLLIN, 0}, {host, count < QUEUE ? POLLIN : 0, 0}};
        struct timespec wait, *timeout = NULL;
        if (count > 0) {
            int64_t left = q[head].due - t;
            wait.tv_sec = left / 1000000000;
            wait.tv_nsec = left % 1000000000;
            timeout = &wait;
        }
        if (ppoll(p, 2, timeout, NULL) < 0) {
            if (errno == EINTR) continue;
            die("ppoll");
        }
        if (p[0].revents & POLLIN) {
            ssize_t n;
            while ((n = read(ctl, buf, sizeof buf)) > 0) {
                if (write(host, buf, n) < 0 && errno != EIO) die("write (host)");
                struct pollfd more = {ctl, POLLIN, 0};
                if (poll(&more, 1, 0) <= 0) break;
            }
        }
        if (p[1].revents & POLLIN) {
            ssize_t n = read(host, buf, sizeof buf);
            if (n > 0) {
                struct frame *f = &q[(head + count) % QUEUE];
                f->due = now_ns() + delay;
                f->len = n;
                f->data = malloc(n);
                if (!f->data) die("malloc");
                memcpy(f->data, buf, n);
                count++;
            }
        }
        if ((p[0].revents | p[1].revents) & (POLLERR | POLLHUP | POLLNVAL)) return 0;
    }
}
