# TCP ping-pong with blocking sockets (they sleep, unlike MPI's busy-polling ranks) between two
# emulated hosts (docs/mpi.md, "Why the delayed links were slow"): the client in host 0 sends
# SIZE bytes after GAP seconds idle, the server in host 1 (10.213.14.2) answers 8 bytes.
#   ip netns exec PREFIX-h1 python3 scripts/netns-tcp-probe.py server SIZE N GAP [nodelay] &
#   ip netns exec PREFIX-h0 python3 scripts/netns-tcp-probe.py client SIZE N GAP [nodelay]
import socket, sys, time, statistics
mode, size, n, gap = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
nodelay = len(sys.argv) > 5 and sys.argv[5] == "nodelay"
if mode == "server":
    s = socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("10.213.14.2", 5555)); s.listen(1); c, _ = s.accept()
    if nodelay: c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    for i in range(n):
        got = 0
        while got < size:
            b = c.recv(1 << 20)
            if not b: sys.exit()
            got += len(b)
        c.sendall(b"x" * 8)
else:
    c = socket.create_connection(("10.213.14.2", 5555))
    if nodelay: c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    buf = b"y" * size; ts = []
    for i in range(n):
        if gap: time.sleep(gap)
        t0 = time.perf_counter(); c.sendall(buf)
        got = 0
        while got < 8: got += len(c.recv(64))
        ts.append(time.perf_counter() - t0)
    ts = ts[5:]; ts.sort()
    q = lambda f: ts[int(f * (len(ts) - 1))] * 1e6
    print(f"tcp size {size} gap {gap*1e3:.1f}ms nodelay={nodelay}: p25 {q(.25):.0f} p50 {q(.5):.0f} p75 {q(.75):.0f} p90 {q(.9):.0f} us")
