//! The `netns` profile of `scaling` (issue #14, item 4): MPI master–worker runs on emulated
//! hosts (`scripts/netns-cluster`, one rank per network namespace, TCP over veths shaped by
//! `tc`), one link setting at a time, each run set beside the simulator's prediction for the
//! same link — the validation of the simulator's α–β network model ([`ptlab::sim::Network`]).
//!
//! What the simulator is given, per run: the run's own job durations (its `--stats` units
//! as the cost map, so the ranks' rendering speed on the shared cores is measured, not
//! modelled: the link is the variable), the protocol and job shape, and the link: α = half
//! the 10th-percentile MPI round trip of an 8-byte message between two hosts
//! (`scripts/netns-pingpong.c`, measured after every `up`: the simulator is given the
//! measured α, not the `--link`'s nominal delay; a low quantile because the busy-polling
//! ranks' waits for a core are the CPU's, not the link's), β = the tbf rate (bits / 8; the TCP/IP
//! and UCX headers on the wire are not modelled) for every link out of a host; the root's
//! ingress (which bounds gathers) is `(ranks − 1)·β`, because only each host's egress is
//! shaped and the bridge is not, so the workers' contributions arrive side by side. A
//! link's `delay D` is netem's where the kernel has sch_netem and `scripts/netns-relay.c`'s
//! where it has not (this machine; the relay runs SCHED_FIFO, so that frames do not wait
//! for a core behind the ranks — docs/mpi.md): either way α is what the ping-pong measures.
//!
//! The `beyond` part ([`beyond`], profile `netns-beyond`; issue #14, item 6) measures the
//! simulator's claims for ptlab's own policies against CyclesPhi's at small scale: each
//! variant (as `ptlab render` takes it) on the same emulated hosts and link, beside the
//! simulator's prediction for the same setup (`<profile>_beyond.csv`).
//!
//! Messages and bytes are counted as `sched::mpi::CommStats` counts them — payload of the
//! messages every worker sent or received (the one-byte finish broadcasts of
//! `blocking-rounds` are not counted) — summed over the workers; the simulator counts the
//! same way. The bytes each host's veth carried (`netns-cluster run`: headers, the scene
//! broadcast, start-up and heartbeats included) are recorded beside them.

use anyhow::{Context, Result, bail};
use ptlab::sim::measured::Measured as Trace;
use ptlab::sim::{Cluster, CostMap, Costs, Job, JobShape, LocalCosts, Network, Policy, Protocol};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Namespace prefix of the experiment's emulated hosts (distinct from the tests' `ptlab`).
pub const PREFIX: &str = "ptscal";

/// An emulated cluster that is taken down when dropped (also after an error).
pub struct Hosts {
    script: PathBuf,
    pub link: String,
    /// α: half the 10th-percentile MPI round trip of 8 bytes, s.
    pub latency_s: f64,
}

impl Hosts {
    /// `netns-cluster up hosts --link "rate R"` and the link's measured latency.
    pub fn up(root: &Path, hosts: u32, link: &str, tmp: &Path) -> Result<Hosts> {
        let script = root.join("scripts/netns-cluster");
        let mut h = Hosts {
            script,
            link: link.to_string(),
            latency_s: f64::NAN,
        };
        h.down();
        let out = h
            .cmd()
            .args(["up", &hosts.to_string(), "--link", link])
            .output()
            .context("running scripts/netns-cluster up")?;
        if !out.status.success() {
            bail!(
                "netns-cluster up {hosts} --link `{link}` failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        h.latency_s = h.ping(root, tmp)?;
        Ok(h)
    }

    fn cmd(&self) -> Command {
        let mut c = Command::new(&self.script);
        c.env("PTLAB_NETNS_PREFIX", PREFIX);
        c
    }

    fn down(&self) {
        let _ = self.cmd().arg("down").output();
    }

    /// `netns-cluster run --hosts 0,…,ranks−1 --` followed by mpiexec's arguments.
    pub fn launcher(&self, ranks: u32) -> Command {
        let hosts: Vec<String> = (0..ranks).map(|i| i.to_string()).collect();
        let mut c = self.cmd();
        c.args(["run", "--hosts", &hosts.join(","), "--"]);
        c
    }

    /// Half the 10th-percentile round trip of an 8-byte MPI message between hosts 0 and 1
    /// (`scripts/netns-pingpong.c`).
    fn ping(&self, root: &Path, tmp: &Path) -> Result<f64> {
        let exe = tmp.join("netns-pingpong");
        if !exe.exists() {
            let out = Command::new("mpicc.mpich")
                .arg("-O2")
                .arg("-o")
                .arg(&exe)
                .arg(root.join("scripts/netns-pingpong.c"))
                .output()
                .context("compiling scripts/netns-pingpong.c with mpicc.mpich")?;
            if !out.status.success() {
                bail!(
                    "mpicc.mpich scripts/netns-pingpong.c: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
        let out = self
            .launcher(2)
            .args(["-n", "2"])
            .arg(&exe)
            .output()
            .context("running the ping-pong")?;
        let text = String::from_utf8_lossy(&out.stdout);
        text.lines()
            .find_map(|l| l.strip_prefix("half_rtt_s "))
            .and_then(|v| v.trim().parse().ok())
            .with_context(|| {
                format!(
                    "ping-pong over `{}` printed no `half_rtt_s` ({}): {text} {}",
                    self.link,
                    out.status,
                    String::from_utf8_lossy(&out.stderr)
                )
            })
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        self.down();
    }
}

/// The shaped rate of a `--link` (`rate 50mbit`), bytes per second.
pub fn rate_bytes_per_s(link: &str) -> Result<f64> {
    let words: Vec<&str> = link.split_whitespace().collect();
    let Some(r) = words
        .iter()
        .position(|w| *w == "rate")
        .and_then(|i| words.get(i + 1))
    else {
        bail!("netns link `{link}`: expected `rate R` (tbf; this kernel has no sch_netem)");
    };
    let r = r.to_ascii_lowercase();
    let (num, mult) = [("gbit", 1e9), ("mbit", 1e6), ("kbit", 1e3), ("bit", 1.0)]
        .iter()
        .find_map(|(s, m)| r.strip_suffix(s).map(|n| (n.to_string(), *m)))
        .with_context(|| {
            format!("netns link `{link}`: rate `{r}` needs gbit, mbit, kbit or bit")
        })?;
    let v: f64 = num
        .parse()
        .with_context(|| format!("netns link `{link}`: rate `{r}`"))?;
    Ok(v * mult / 8.0)
}

/// Σ over hosts of the bytes each host's veth sent (`netns-cluster run`'s stderr lines
/// `… sent N bytes, received M bytes over its veth`).
pub fn veth_bytes(stderr: &str) -> u64 {
    stderr
        .lines()
        .filter(|l| l.ends_with("over its veth"))
        .filter_map(|l| {
            let after = l.split(" sent ").nth(1)?;
            after.split(' ').next()?.parse::<u64>().ok()
        })
        .sum()
}

/// What the workers exchanged, as their `CommStats` count it (module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct Comm {
    pub messages: u64,
    pub bytes: u64,
    pub rounds: u64,
}

pub fn comm_of(stats: &serde_json::Value) -> Comm {
    let mut c = Comm {
        rounds: stats["run"]["rounds"].as_u64().unwrap_or(0),
        ..Default::default()
    };
    for r in stats["ranks"].as_array().map_or(&[][..], |a| a.as_slice()) {
        if r["rank"].as_i64().unwrap_or(0) == 0 {
            continue;
        }
        let n = |k: &str| r[k].as_f64().unwrap_or(0.0) as u64;
        c.messages += n("messages_sent") + n("messages_received");
        c.bytes += n("bytes_sent") + n("bytes_received");
    }
    c
}

/// The simulator's prediction of a measured master–worker run (`stats`: its `--stats`
/// file) on a link of `latency_s`, `bytes_per_s` (module docs).
pub fn predict(
    stats: &Path,
    protocol: &str,
    job: &str,
    ranks: u32,
    threads: usize,
    latency_s: f64,
    bytes_per_s: f64,
) -> Result<ptlab::sim::Outcome> {
    let m = Trace::load(stats)?;
    let map = CostMap::from_units(m.width, m.height, m.spp, &m.units)
        .with_context(|| format!("cost map from {}", stats.display()))?;
    let costs = Costs::new(map, m.width, m.height, 1.0)?;
    let shape = parse_job(job)?;
    let mw = |protocol| Policy::MasterWorker {
        shape,
        protocol,
        prefetch: false,
        master_renders: false,
        task_px: ptlab::sched::guided::RANK_CHUNK_PX,
    };
    // CyclesPhi's master is a node of its own: `nodes` counts its clients.
    let (policy, nodes) = match protocol {
        "cyclesphi" => (
            Policy::CyclesPhi {
                shape,
                rows: ptlab::sim::RowLayout::Interleaved,
            },
            ranks as usize - 1,
        ),
        "blocking-rounds" => (mw(Protocol::BlockingRounds), ranks as usize),
        "async" => (mw(Protocol::Async), ranks as usize),
        _ => bail!("netns: no simulator model for protocol `{protocol}`"),
    };
    let network = emulated_network(latency_s, bytes_per_s, ranks);
    let cluster = Cluster {
        nodes,
        threads,
        // The measured job durations already carry the shared cores' speed.
        cores_per_host: f64::INFINITY,
        ranks_per_host: 1,
        process_cores: f64::INFINITY,
        background: 0.0,
        network,
        local: LocalCosts::default(),
    };
    Ok(ptlab::sim::simulate(
        &policy,
        &costs,
        &Job::offline(m.spp),
        &cluster,
        false,
    )?)
}

/// The α–β network of `ranks` emulated hosts (module docs): α measured, β the shaped
/// rate of every host's egress, the root's ingress the sum of the workers' links.
fn emulated_network(latency_s: f64, bytes_per_s: f64, ranks: u32) -> Network {
    Network {
        latency_s,
        link_bw: bytes_per_s,
        root_bw: bytes_per_s * (ranks.max(2) - 1) as f64,
        // α is a measured end-to-end time, the endpoints' overheads included.
        overhead_s: 0.0,
        eager_limit: 64 * 1024,
    }
}

/// The simulator's model of an MPI scheduler variant as `ptlab render` takes it
/// (`mpi-master-worker --protocol async --job rows:1 --prefetch`, `mpi-static-rows
/// --frame-format u8`) on `ranks` hosts, and the nodes it is simulated on: CyclesPhi's
/// master is a node of its own, so `nodes` counts its clients; the other policies count
/// every rank (their master's share is part of their model).
pub fn sim_policy(variant: &str, ranks: u32) -> Result<(Policy, usize)> {
    let words: Vec<&str> = variant.split_whitespace().collect();
    match words.first().copied() {
        Some("mpi-master-worker") => {
            let mut protocol = None;
            let mut rest = Vec::new();
            let mut k = 1;
            while k < words.len() {
                if words[k] == "--protocol" {
                    protocol = words.get(k + 1).copied();
                    k += 2;
                } else {
                    rest.push(words[k]);
                    k += 1;
                }
            }
            let protocol = protocol
                .with_context(|| format!("netns variant `{variant}`: needs --protocol P"))?;
            if protocol == "cyclesphi" {
                let shape = match rest.as_slice() {
                    [] => JobShape::Rows(1),
                    ["--job", j] => parse_job(j)?,
                    _ => bail!(
                        "netns variant `{variant}`: the cyclesphi model takes only --job \
                         (its master is a node of its own and never renders)"
                    ),
                };
                let rows = ptlab::sim::RowLayout::Interleaved;
                return Ok((Policy::CyclesPhi { shape, rows }, ranks as usize - 1));
            }
            let spec = format!("mpi-mw-{protocol} {}", rest.join(" "));
            Ok((Policy::parse_spec(&spec)?, ranks as usize))
        }
        Some("mpi-static-rows") => Ok((Policy::parse_spec(variant)?, ranks as usize)),
        _ => bail!("netns variant `{variant}`: expected mpi-master-worker … or mpi-static-rows …"),
    }
}

/// Columns of `<profile>_beyond.csv`: one row per measured run of a `netns_beyond`
/// variant, beside the simulator's prediction for the same hosts and link. `measured_s` is
/// the run's wall time (offline) or its median frame latency (interactive), and
/// `simulated_s` the same quantity simulated.
pub const BEYOND_HEADER: [&str; 18] = [
    "scene",
    "mode",
    "backend",
    "scheduler",
    "ranks",
    "threads",
    "repeat",
    "link",
    "rate_bit_per_s",
    "latency_s",
    "measured_s",
    "simulated_s",
    "time_error",
    "result_bytes_per_px",
    "veth_bytes",
    "film_hash",
    "loadavg",
    "git_commit",
];

/// Issue #14, item 6 at small scale: every `netns_beyond` variant on `max(ranks)`
/// emulated hosts (one thread each) at every link, `mp.repeats` times, measured beside
/// the simulator (module docs). The simulator gets, per run:
/// * offline variants: the run's own job durations as the cost map (as [`predict`]), the
///   measured α and the shaped β;
/// * interactive variants (`mpi-static-rows`): the per-sample pixel costs of the first
///   variant's run on the same link and repeat (an offline master–worker run whose
///   master does not render: its `ranks − 1` render threads fit the 2 cores, so its job
///   durations are the cores' full speed), and the emulated machine's real CPU budget:
///   `ranks` rendering ranks on the machine's cores (`cores_per_host` = cores,
///   `ranks_per_host` = ranks: a frame's rows render at cores / ranks of a core each
///   where ranks exceed cores) — a machine fact, not a fitted number.
///
/// `spp` offline samples and `frames` 1-spp frames: with `frames == spp` every run's film
/// hash must be the same (the determinism contract across variants, checked here).
pub fn beyond(
    root: &Path,
    mp: &super::MpiProfile,
    res: u32,
    spp: u32,
    frames: u32,
    out: &Path,
    tmp: &Path,
) -> Result<()> {
    use super::common::{ResumableCsv, fmt, loadavg};
    let ranks = *mp.ranks.iter().max().context("netns_beyond needs ranks")?;
    let threads = 1;
    let first = mp.netns_beyond.first().expect("netns_beyond is not empty");
    match sim_policy(first, ranks)? {
        (
            Policy::MasterWorker {
                master_renders: false,
                ..
            },
            _,
        ) => {}
        _ => bail!(
            "netns_beyond: the first variant (`{first}`) must be an offline master–worker \
             variant whose master does not render (its costs are the interactive variants')"
        ),
    }
    let mut csv = ResumableCsv::open(out, &BEYOND_HEADER, 7, 1)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    for link in &mp.netns_links {
        let mut hosts: Option<Hosts> = None;
        for name in &mp.scenes {
            let scene_path = root.join(format!("data/scenes/{name}/scene.xml"));
            for rep in 0..mp.repeats {
                let cost_stats = tmp.join(format!("beyond-costs-{rep}.json"));
                for variant in &mp.netns_beyond {
                    let (policy, nodes) = sim_policy(variant, ranks)?;
                    let interactive = matches!(policy, Policy::StaticRowsGather { .. });
                    let mode = if interactive {
                        "interactive"
                    } else {
                        "offline"
                    };
                    let key = [
                        name.clone(),
                        mode.to_string(),
                        format!("netns {link}"),
                        variant.clone(),
                        ranks.to_string(),
                        threads.to_string(),
                        rep.to_string(),
                    ];
                    if csv.is_complete(&key) {
                        continue;
                    }
                    if hosts.is_none() {
                        let h = Hosts::up(root, ranks, link, tmp)?;
                        eprintln!(
                            "scaling (beyond): {ranks} emulated hosts, link `{link}`, MPI half round trip {:.1} µs",
                            h.latency_s * 1e6
                        );
                        hosts = Some(h);
                    }
                    let h = hosts.as_ref().expect("hosts are up");
                    let mut sched = vec!["--scheduler".to_string()];
                    sched.extend(variant.split_whitespace().map(String::from));
                    let n = if interactive { frames } else { spp };
                    if interactive {
                        sched.extend(["--frames".to_string(), frames.to_string()]);
                    }
                    let (m, _, stderr) = super::mpi_run(
                        mp,
                        &scene_path,
                        res,
                        ranks,
                        threads,
                        &sched,
                        n,
                        tmp,
                        Some(h),
                    )?;
                    let stats = tmp.join("mpi-stats.json");
                    if variant == first {
                        std::fs::copy(&stats, &cost_stats)?;
                    }
                    let bw = rate_bytes_per_s(&h.link)?;
                    let source = if interactive { &cost_stats } else { &stats };
                    if !source.exists() {
                        bail!(
                            "netns_beyond: the costs of `{first}` (repeat {rep}, link `{link}`) \
                             are gone; move {} away and run the profile afresh",
                            out.display()
                        );
                    }
                    let t = Trace::load(source)?;
                    let map = CostMap::from_units(t.width, t.height, t.spp, &t.units)
                        .with_context(|| format!("cost map from {}", source.display()))?;
                    let costs = Costs::new(map, t.width, t.height, 1.0)?;
                    let (job, cores_per_host, ranks_per_host) = match policy {
                        Policy::StaticRowsGather { bytes_per_px, .. } => {
                            (Job::frame(bytes_per_px), cores, ranks as usize)
                        }
                        _ => (Job::offline(spp), f64::INFINITY, 1),
                    };
                    let cluster = Cluster {
                        nodes,
                        threads,
                        cores_per_host,
                        ranks_per_host,
                        process_cores: f64::INFINITY,
                        background: 0.0,
                        network: emulated_network(h.latency_s, bw, ranks),
                        local: LocalCosts::default(),
                    };
                    let sim = ptlab::sim::simulate(&policy, &costs, &job, &cluster, false)?;
                    let sim_s = if interactive {
                        sim.frame_ns
                    } else {
                        sim.wall_ns
                    } * 1e-9;
                    let mut r = key.to_vec();
                    r.extend([
                        link.clone(),
                        fmt(bw * 8.0),
                        format!("{:.4e}", h.latency_s),
                        format!("{:.6e}", m.time_s),
                        format!("{:.6e}", sim_s),
                        fmt(sim_s / m.time_s - 1.0),
                        job.result_bytes_per_px.to_string(),
                        veth_bytes(&stderr).to_string(),
                        format!("{:016x}", m.film_hash),
                        loadavg(),
                        ptlab::provenance::GIT_COMMIT.to_string(),
                    ]);
                    csv.append(&r)?;
                }
            }
        }
        drop(hosts);
    }
    let rows = super::common::read_rows(out)?;
    write_claims(mp, &rows, &out.with_file_name(claims_name(out)))?;
    if frames == spp {
        let hashes: std::collections::BTreeSet<&str> =
            rows.iter().map(|r| r["film_hash"].as_str()).collect();
        if hashes.len() > 1 {
            bail!(
                "{}: the variants' film hashes differ ({hashes:?}): every variant renders \
                 the same {spp} samples per pixel and must give the same image",
                out.display()
            );
        }
    }
    Ok(())
}

fn claims_name(out: &Path) -> String {
    let stem = out
        .file_stem()
        .map_or("beyond".into(), |s| s.to_string_lossy().into_owned());
    format!("{stem}_claims.csv")
}

/// `<profile>_beyond_claims.csv`: per link and `[baseline, policy]` claim, the median over
/// repeats of the measured and of the simulated time of each, and baseline ÷ policy
/// (> 1: the policy is faster), so that a claim reads off one row.
fn write_claims(
    mp: &super::MpiProfile,
    rows: &[std::collections::BTreeMap<String, String>],
    path: &Path,
) -> Result<()> {
    use super::common::{fmt, min_med_max, write_csv};
    let median = |link: &str, variant: &str, col: &str| -> Result<f64> {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r["link"] == link && r["scheduler"] == variant)
            .map(|r| r[col].parse::<f64>())
            .collect::<Result<_, _>>()?;
        if v.is_empty() {
            bail!("netns_claims: no runs of `{variant}` on link `{link}`");
        }
        Ok(min_med_max(v).1)
    };
    let mut out = Vec::new();
    for link in &mp.netns_links {
        for [base, policy] in &mp.netns_claims {
            let (bm, pm) = (
                median(link, base, "measured_s")?,
                median(link, policy, "measured_s")?,
            );
            let (bs, ps) = (
                median(link, base, "simulated_s")?,
                median(link, policy, "simulated_s")?,
            );
            out.push(vec![
                link.clone(),
                base.clone(),
                policy.clone(),
                fmt(bm),
                fmt(pm),
                fmt(bm / pm),
                fmt(bs),
                fmt(ps),
                fmt(bs / ps),
            ]);
        }
    }
    write_csv(
        path,
        &[
            "link",
            "baseline",
            "policy",
            "measured_baseline_s",
            "measured_policy_s",
            "measured_ratio",
            "simulated_baseline_s",
            "simulated_policy_s",
            "simulated_ratio",
        ],
        &out,
    )
}

fn parse_job(job: &str) -> Result<JobShape> {
    if let Some(n) = job.strip_prefix("rows:") {
        return Ok(JobShape::Rows(n.parse().context("--job rows:N")?));
    }
    if let Some((w, h)) = job.strip_prefix("tile:").and_then(|t| t.split_once('x')) {
        return Ok(JobShape::Tile(
            w.parse().context("--job tile:WxH")?,
            h.parse().context("--job tile:WxH")?,
        ));
    }
    bail!("--job `{job}`: expected rows:N or tile:WxH")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_and_veth_lines_parse() {
        assert_eq!(rate_bytes_per_s("rate 50mbit").unwrap(), 6.25e6);
        assert_eq!(rate_bytes_per_s("rate 1gbit").unwrap(), 1.25e8);
        assert!(rate_bytes_per_s("delay 20us").is_err());
        let err = "netns-cluster: ptscal-h0 (10.213.14.1) sent 100 bytes, received 7 bytes over its veth\n\
                   netns-cluster: ptscal-h1 (10.213.14.2) sent 23 bytes, received 9 bytes over its veth";
        assert_eq!(veth_bytes(err), 123);
    }

    /// The beyond variants map onto the simulator's models as `ptlab render` means them:
    /// CyclesPhi's master is a node of its own (2 clients on 3 hosts), the other policies
    /// count every rank; options carry over (prefetch, job shape, frame bytes).
    #[test]
    fn variants_map_onto_the_simulator() {
        let (p, n) = sim_policy("mpi-master-worker --protocol cyclesphi --job rows:1", 3).unwrap();
        assert!(
            matches!(
                p,
                Policy::CyclesPhi {
                    shape: JobShape::Rows(1),
                    ..
                }
            ),
            "{p:?}"
        );
        assert_eq!(n, 2);
        let (p, n) = sim_policy(
            "mpi-master-worker --protocol async --job rows:1 --prefetch",
            3,
        )
        .unwrap();
        assert!(
            matches!(
                p,
                Policy::MasterWorker {
                    shape: JobShape::Rows(1),
                    protocol: Protocol::Async,
                    prefetch: true,
                    master_renders: false,
                    task_px: 16
                }
            ),
            "{p:?}"
        );
        assert_eq!(n, 3);
        let (p, _) = sim_policy("mpi-static-rows --frame-format u8", 3).unwrap();
        assert!(
            matches!(
                p,
                Policy::StaticRowsGather {
                    bytes_per_px: 3,
                    ..
                }
            ),
            "{p:?}"
        );
        assert!(sim_policy("mpi-master-worker --job rows:1", 3).is_err());
        assert!(sim_policy("mpi-master-worker --protocol cyclesphi --prefetch", 3).is_err());
        assert!(sim_policy("dynamic-rows", 3).is_err());
        // Gathers enter the root through every worker's link side by side.
        assert_eq!(emulated_network(1e-5, 1e6, 3).root_bw, 2e6);
    }
}
