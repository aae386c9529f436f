//! Report section of the `simulate` experiment (issue #8): predicted strong scaling of
//! every scheduler on 1…1024 Salomon nodes beside the slides' CyclesPhi points, where each
//! falls below 90 % efficiency and why, and the simulator's validation errors on this
//! machine. Reads `results/simulate/<profile>_*.csv` (`medium`, else `full`, else `quick`)
//! and `validate.csv`.

use std::collections::BTreeMap;
use std::path::Path;

type Row = BTreeMap<String, String>;

fn read(path: &Path) -> anyhow::Result<Option<Vec<Row>>> {
    if !path.exists() {
        return Ok(None);
    }
    let mut rdr = csv::Reader::from_path(path)?;
    let h: Vec<String> = rdr.headers()?.iter().map(str::to_string).collect();
    let mut out = Vec::new();
    for r in rdr.records() {
        let r = r?;
        out.push(
            h.iter()
                .cloned()
                .zip(r.iter().map(str::to_string))
                .collect(),
        );
    }
    Ok(Some(out))
}

fn num(r: &Row, k: &str) -> f64 {
    r.get(k).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}

fn pct(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{:.0} %", 100.0 * v)
    }
}

/// The section's Markdown, or `None` when the experiment has not been run. `results` is
/// the `reports/results` directory; figure links are relative to `reports/`.
/// The Markdown alone, for `tests/sim.rs` (the report calls [`section_parts`]).
#[allow(dead_code)]
pub fn section(results: &Path) -> anyhow::Result<Option<String>> {
    Ok(section_parts(results, &["medium", "full", "quick"])?.map(|p| p.body))
}

/// A section's parts: the profile it reports, its Markdown and its findings (the report's
/// `Section`; this file is also compiled alone by `tests/sim.rs`, hence no crate types).
#[allow(dead_code)] // `tests/sim.rs` reads only `body`
pub struct Parts {
    pub profile: String,
    pub body: String,
    pub findings: Vec<String>,
}

/// The section for the first of `profiles` with a scaling table.
pub fn section_parts(results: &Path, profiles: &[&str]) -> anyhow::Result<Option<Parts>> {
    let dir = results.join("simulate");
    let Some(profile) = profiles
        .iter()
        .copied()
        .find(|p| dir.join(format!("{p}_scaling.csv")).is_file())
    else {
        return Ok(None);
    };
    let Some(rows) = read(&dir.join(format!("{profile}_scaling.csv")))? else {
        return Ok(None);
    };
    let below = read(&dir.join(format!("{profile}_below90.csv")))?.unwrap_or_default();
    let mut md = String::new();
    md.push_str("## Simulated strong scaling to 1024 nodes\n\n");
    md.push_str(
        "A simulation is deterministic: it has no replicates and no timing noise. Its \
         uncertainty is the model's, which the validation below bounds on this machine and \
         the CyclesPhi reproduction bounds against the slides.\n\n",
    );
    let mut findings = Vec::new();
    for mode in ["offline", "interactive"] {
        let of: Vec<&Row> = below.iter().filter(|r| r["mode"] == mode).collect();
        let first = |r: &Row| r["first_below_90"].parse::<f64>().unwrap_or(f64::INFINITY);
        let best = of.iter().max_by(|a, b| first(a).total_cmp(&first(b)));
        let worst = of.iter().min_by(|a, b| first(a).total_cmp(&first(b)));
        if let (Some(b), Some(w)) = (best, worst) {
            let when = |r: &Row| {
                if r["first_below_90"].is_empty() {
                    "never (to 1024 nodes)".to_string()
                } else {
                    format!("at {} nodes", r["first_below_90"])
                }
            };
            findings.push(format!(
                "{mode} ({}): `{}` stays longest above 90 % efficiency (falls below {}; \
                 {} at 64 nodes); `{}` falls first, {} ({}) \
                 ([figure](figures/simulate_{profile}_{mode}.png)).",
                if mode == "offline" {
                    "1920×1080, 1024 spp"
                } else {
                    "1-spp frames"
                },
                b["scheduler"],
                when(b),
                pct(num(b, "efficiency_64")),
                w["scheduler"],
                when(w),
                w["cause"],
            ));
        }
    }
    if let Some(fit) = read(&dir.join("cyclesphi_slides.csv"))? {
        for mode in ["offline", "interactive"] {
            let g: Vec<&Row> = fit
                .iter()
                .filter(|r| r["mode"] == mode && r["scheduler"] == "cyclesphi")
                .collect();
            if !g.is_empty() {
                let worst = g.iter().fold(0.0f64, |a, r| a.max(num(r, "error").abs()));
                findings.push(format!(
                    "CyclesPhi as built, {mode}: the slides' Salomon times reproduced within \
                     {:.1} % at every node count 1–64 with one fitted per-node speed \
                     ([section](#simulate)).",
                    100.0 * worst
                ));
            }
        }
    }
    md.push_str(
        "`simulate` (`src/sim/`) replays every scheduler's decisions in simulated time from a \
         measured per-pixel cost map (a 1-thread `dynamic-pixels --chunk 16` trace of \
         `large-mesh` at 192×108, rescaled to 1920×1080) on Salomon nodes (24 cores, one \
         rank per node, InfiniBand FDR56: α = 1.5 µs, β = 6 GB/s, sourced in \
         `src/sim/network.rs`). Speedup is against the same scheduler on one node; the \
         dashed line is the linear ideal, the dotted one the slides' CyclesPhi times on \
         Salomon (Tatra T87, 1920×1080) normalised to their 1-node time. Shared-memory \
         schedulers beyond one node are their distributed analogues (module docs of \
         `ptlab::sim`). Core speed is this machine's (`speed = 1`): absolute times are \
         indicative, speedups and efficiencies are the result.\n\n",
    );
    for mode in ["offline", "interactive"] {
        md.push_str(&format!(
            "![{mode} strong scaling](figures/simulate_{profile}_{mode}.svg)\n\n"
        ));
    }
    // Efficiency table at selected node counts.
    let picks = [2.0, 8.0, 64.0, 256.0, 1024.0];
    for mode in ["offline", "interactive"] {
        let mut by: BTreeMap<String, BTreeMap<u64, f64>> = BTreeMap::new();
        let mut t1: BTreeMap<String, f64> = BTreeMap::new();
        for r in rows.iter().filter(|r| r["mode"] == mode) {
            let n = num(r, "nodes");
            by.entry(r["scheduler"].clone())
                .or_default()
                .insert(n as u64, num(r, "efficiency"));
            if n == 1.0 {
                t1.insert(r["scheduler"].clone(), num(r, "wall_s"));
            }
        }
        let unit = if mode == "offline" { "s" } else { "ms" };
        let scale = if mode == "offline" { 1.0 } else { 1e3 };
        md.push_str(&format!(
            "**{mode}** ({}) — parallel efficiency by node count\n\n| scheduler | 1 node ({unit}) |",
            if mode == "offline" { "1024 spp" } else { "one 1-spp frame" }
        ));
        for n in picks {
            md.push_str(&format!(" {n} |"));
        }
        md.push_str("\n|---|---|");
        md.push_str(&"---|".repeat(picks.len()));
        md.push('\n');
        for (s, e) in &by {
            md.push_str(&format!(
                "| {s} | {:.1} |",
                t1.get(s).copied().unwrap_or(f64::NAN) * scale
            ));
            for n in picks {
                md.push_str(&format!(
                    " {} |",
                    pct(e.get(&(n as u64)).copied().unwrap_or(f64::NAN))
                ));
            }
            md.push('\n');
        }
        let slides = if mode == "offline" {
            494.0 / (8.0 * 64.0)
        } else {
            750.0 / (14.0 * 64.0)
        };
        md.push_str(&format!(
            "\nCyclesPhi on Salomon (slides), 64 nodes: {}. `mpi-mw-blocking-rounds` is \
             ptlab's rounds that wait for every job (called `rounds`, and wrongly \
             CyclesPhi's, before issue #14); CyclesPhi's own protocol is reproduced below.\n\n",
            pct(slides)
        ));
    }
    if let Some(fit) = read(&dir.join("cyclesphi_slides.csv"))? {
        md.push_str(&cyclesphi_section(&fit));
    }
    if let Some(b) = read(&dir.join("beyond_scaling.csv"))? {
        md.push_str(&beyond_section(&b, &mut findings));
        let scaling = results.join("scaling");
        if let (Some(m), Some(c)) = (
            read(&scaling.join("netns-beyond_beyond.csv"))?,
            read(&scaling.join("netns-beyond_beyond_claims.csv"))?,
        ) {
            md.push_str(&beyond_measured(&b, &m, &c, &mut findings));
        }
    }
    if let Some(l) = read(&results.join("scaling/netns_links.csv"))? {
        md.push_str(&netns_section(&l, &mut findings));
    }
    if !below.is_empty() {
        md.push_str(
            "**Where efficiency first falls below 90 %, and why** (from the simulated root \
             utilisation, units per node and imbalance at that node count)\n\n\
             | mode | scheduler | 64-node efficiency | first < 90 % | there | cause | detail |\n\
             |---|---|---|---|---|---|---|\n",
        );
        for r in &below {
            md.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                r["mode"],
                r["scheduler"],
                pct(num(r, "efficiency_64")),
                r["first_below_90"],
                pct(num(r, "efficiency_there")),
                r["cause"],
                r["detail"]
            ));
        }
        md.push('\n');
    }
    if let Some(v) = read(&dir.join("validate.csv"))? {
        let (mut worst, mut worst_m): (BTreeMap<&str, f64>, BTreeMap<&str, f64>) =
            Default::default();
        for r in &v {
            let g = if r["run"].starts_with("mpi-") {
                "MPI"
            } else {
                "shared-memory"
            };
            let e = worst.entry(g).or_default();
            *e = e.max(num(r, "error").abs());
            let e = worst_m.entry(g).or_default();
            *e = e.max(num(r, "matched_error").abs());
        }
        md.push_str(
            "**Validation on this machine** (`scripts/sim-validate`, then `simulate --profile \
             validate`; large-mesh 96², 32 spp; shared-memory schedulers at 1–2 threads, MPI \
             master–worker and static rows at 1–4 ranks, oversubscribed on 2 cores loaded by \
             other jobs). *Blind*: one calibrated core share for every run; *speed-matched*: \
             each run's own rendering speed, testing the scheduling model alone. Largest \
             errors of the wall (or frame) time:\n\n| group | blind | speed-matched |\n|---|---|---|\n",
        );
        for (g, e) in &worst {
            md.push_str(&format!("| {g} | {} | {} |\n", pct(*e), pct(worst_m[g])));
        }
        md.push_str("\nPer run: `results/simulate/validate.csv`.\n\n");
        if let (Some(b), Some(m)) = (worst.get("shared-memory"), worst_m.get("shared-memory")) {
            findings.push(format!(
                "Simulator against this machine's measurements (shared-memory schedulers): \
                 largest wall-time error {} blind, {} speed-matched.",
                pct(*b),
                pct(*m)
            ));
        }
    }
    Ok(Some(Parts {
        profile: profile.to_string(),
        body: md,
        findings,
    }))
}

/// The slides' tables beside the simulated CyclesPhi (`cyclesphi_slides.csv` of
/// `simulate --profile cyclesphi`), with where each residual comes from.
fn cyclesphi_section(rows: &[Row]) -> String {
    let mut md = String::from(
        "### CyclesPhi reproduced: the slides' Salomon tables\n\n\
         `simulate --profile cyclesphi` models CyclesPhi as `sched::mpi` builds it \
         (`src/sim/policies/cyclesphi.rs`): n rendering clients plus the master on a node of \
         its own (the slides' node count is the clients: 2 nodes are 1.98× one); offline, \
         one-row jobs rendered pixel by pixel (`dynamic, 1`) while the communication thread \
         loops through Gatherv (samples) → Gatherv (row) → Gatherv (rendered rows) → \
         Scatterv (next row) without waiting for any job, each round's time from its \
         message sizes in the α–β FDR model, new rows picked up at the render task's 100 µs \
         poll; interactive, per frame Bcast → every client's fixed rows at 1 spp → Gatherv \
         of half4 display pixels (8 B/px: Cycles' `DisplayBuffer::rgba_half`, which the \
         slides' kernel fills with `omp_convert_to_half_float`) through the root's adapter. \
         **One number is calibrated per mode**: the per-node compute speed over today's \
         large-mesh cost map, fitted to the whole table (the speed minimising the largest \
         relative time error over 1–64 nodes); nothing else is fitted.\n\n",
    );
    let mut groups: BTreeMap<(String, String), Vec<&Row>> = BTreeMap::new();
    for r in rows {
        groups
            .entry((r["mode"].clone(), r["scheduler"].clone()))
            .or_default()
            .push(r);
    }
    for ((mode, sched), g) in groups.iter().rev() {
        let interactive = mode == "interactive";
        let (unit, scale) = if interactive { ("ms", 1e3) } else { ("s", 1.0) };
        let worst = g.iter().fold(0.0f64, |a, r| a.max(num(r, "error").abs()));
        md.push_str(&format!(
            "**{mode}, `{sched}`** (per-node speed {:.3} × the cost map's core; largest time \
             error {:.1} %)\n\n| nodes | slides ({unit}) | simulated ({unit}) | error | slides \
             efficiency | simulated efficiency |\n|---|---|---|---|---|---|\n",
            num(g[0], "speed"),
            100.0 * worst
        ));
        for r in g {
            md.push_str(&format!(
                "| {} | {:.0} | {:.1} | {:+.1} % | {:.3} | {:.3} |\n",
                r["nodes"],
                num(r, "slides_s") * scale,
                num(r, "simulated_s") * scale,
                100.0 * num(r, "error"),
                num(r, "slides_efficiency"),
                num(r, "simulated_efficiency")
            ));
        }
        md.push('\n');
    }
    md.push_str(
        "Where the residuals come from. *Offline*: the slides' times are rounded to whole \
         seconds (8 s at 64 nodes is 7.5–8.5 s, ±6 %), and their 8–32-node efficiencies \
         above 1 (up to 1.05) are superlinear effects no protocol model has (caches); the \
         model's own loss at 64 nodes (97 %) is the tail of 16–17 rows per client, the \
         collective loop costing microseconds per round. *Interactive*: the frame is \
         compute / n plus a gather of the whole half4 frame (16.6 MB, ≈ 2.8 ms through one \
         6 GB/s FDR adapter) that does not shrink with n — that constant is what takes the \
         64-node efficiency to 83 %, as on the slides — while the slides' 16–32-node \
         superlinearity (up to 1.09) is again outside any protocol model, so the fit \
         balances +7 % there against −7 % at one node. *Interleaved vs contiguous*: with \
         contiguous bands the clients holding the expensive terrain rows do more work than \
         those holding the cheap sky (simulated efficiency 66 % already at 4 nodes, 58 % at \
         64), and no single speed brings that table within 28 %; interleaved rows reproduce it, so interleaving is the reading the numbers \
         support and `mpi-static-rows --rows interleaved` is the default. 128–1024 nodes \
         (`results/simulate/cyclesphi_scaling.csv`) extrapolate the same model.\n\n",
    );
    md
}

/// ptlab's own MPI policies beside the faithful CyclesPhi baseline (`simulate --profile
/// beyond`, issue #14 item 6): times and efficiencies at 1, 64, 256 and 1024 nodes, and the
/// best policy per mode at 64 nodes against the goals (98 % offline, 90 % interactive).
fn beyond_section(rows: &[Row], findings: &mut Vec<String>) -> String {
    let mut md = String::from(
        "### Beyond CyclesPhi: ptlab's own policies on the slides' benchmark\n\n\
         `simulate --profile beyond` (`results/simulate/beyond_scaling.csv`): every policy on \
         the same Salomon nodes at the per-node speed fitted for `cyclesphi` above, `n` \
         rendering nodes (a master that does not render has a node of its own, as \
         CyclesPhi's; `mpi-static-rows` renders on every node, the root included). \
         Efficiency is each policy's own T(1)/(n·T(n)); *vs CyclesPhi* is the time against \
         `cyclesphi`'s at the same n.\n\n",
    );
    let at = |sched: &str, mode: &str, n: &str| {
        rows.iter()
            .find(|r| r["scheduler"] == sched && r["mode"] == mode && r["nodes"] == n)
    };
    for (mode, unit, scale) in [("offline", "s", 1.0), ("interactive", "ms", 1e3)] {
        let mut scheds: Vec<&str> = Vec::new();
        for r in rows.iter().filter(|r| r["mode"] == mode) {
            if !scheds.contains(&r["scheduler"].as_str()) {
                scheds.push(&r["scheduler"]);
            }
        }
        md.push_str(&format!(
            "**{mode}** ({unit}; efficiency in brackets)\n\n| scheduler | 1 | 64 | 256 | 1024 | vs CyclesPhi at 64 | root busy at 64 |\n|---|---|---|---|---|---|---|\n"
        ));
        let base64 = at("cyclesphi", mode, "64").map(|r| num(r, "wall_s"));
        let mut best: Option<(&str, f64, f64)> = None;
        for s in &scheds {
            let cell = |n: &str| {
                at(s, mode, n).map_or("–".to_string(), |r| {
                    format!(
                        "{:.2} ({:.1} %)",
                        num(r, "wall_s") * scale,
                        100.0 * num(r, "efficiency")
                    )
                })
            };
            let r64 = at(s, mode, "64");
            let vs = match (r64, base64) {
                (Some(r), Some(b)) => format!("{:+.1} %", 100.0 * (num(r, "wall_s") / b - 1.0)),
                _ => "–".into(),
            };
            md.push_str(&format!(
                "| {s} | {} | {} | {} | {} | {vs} | {} |\n",
                cell("1"),
                cell("64"),
                cell("256"),
                cell("1024"),
                r64.map_or("–".into(), |r| pct(num(r, "master_utilisation")))
            ));
            if let Some(r) = r64 {
                let e = num(r, "efficiency");
                if best.is_none_or(|b| e > b.1) {
                    best = Some((s, e, num(r, "wall_s")));
                }
            }
        }
        md.push('\n');
        if let (Some((s, e, t)), Some(b)) = (best, base64) {
            let goal = if mode == "offline" { 0.98 } else { 0.90 };
            findings.push(format!(
                "Beyond CyclesPhi, {mode}, 64 nodes (simulated): best policy `{s}` at {:.1} % \
                 efficiency (goal {:.0} %: {}), {:+.1} % time against CyclesPhi's.",
                100.0 * e,
                100.0 * goal,
                if e >= goal { "met" } else { "not met" },
                100.0 * (t / b - 1.0)
            ));
        }
    }
    md.push_str(
        "Why, from the model. *Interactive*: the frame is compute / n plus the gather of \
         every remote display pixel through the root's one adapter, which does not shrink \
         with n (the root's adapter is busy for the share in the last column). Compact \
         frames cut that constant: half4 (8 B/px, CyclesPhi's) ties `cyclesphi` — the same \
         protocol on one node fewer — while f16 (6 B/px) and 8-bit sRGB `u8` (3 B/px, the \
         slides' `film_convert_byte`) beat it from 8 and 4 nodes on, by more the more nodes \
         (below that, within 0.5 %: the root's serial encode); f32 (ptlab's default, \
         12 B/px) is worse, and contiguous bands lose to interleaved rows by the imbalance \
         of the image's rows (2–256 nodes). *Offline*: all the time is rendering; with \
         one-row jobs (`cyclesphi`, `async --job rows:1`) the loss at 64 nodes is the tail \
         of 16–17 row jobs per node: the model's `async rows:1` loses 2.9 % of 64·T(64) as \
         ranks idle after their last job and nothing elsewhere (prefetch helps at 64 and \
         hurts at 256, where a worker sits on a second job in the tail). `--job guided` \
         (ptlab's own, `sched::guided`: OpenMP `schedule(guided)` sizes — ⌈unassigned \
         pixels ÷ rendering ranks⌉ — capped at one row and at least MIN = 24 threads × 16 \
         px = 384 px) keeps one-row jobs until fewer than one row per rank is left, then \
         hands out partial rows shrinking to 384 px (1185 jobs at 64 nodes, 2785 at 1024). \
         At 64 nodes it cuts the ranks' end idle from 2.9 % to 0.9 % but renders the small \
         jobs less efficiently inside the rank (a 384-px job is one 16-px task per thread, \
         so a rank waits for its slowest task): 97.9 %, and 12.1 % slower than `cyclesphi` \
         because every job pays that wait — the one-node time is 548.6 s against 486.8 s, \
         where CyclesPhi's client schedules pixels one at a time (`schedule(dynamic, 1)`). \
         `--task-px 1` renders ptlab's jobs in per-pixel rayon tasks as CyclesPhi does, and \
         guided's MIN follows the stated rule (threads × task px = 24 px, 1388 jobs at 64 \
         nodes): the one-node time falls to CyclesPhi's (486.7 s) and `async --job guided \
         --task-px 1` is the best offline policy from 64 nodes on: 99.2 % at 64 nodes \
         (1.9 % faster than `cyclesphi`), 97.5 % at 256 (10.5 % faster), 79.9 % at 1024 \
         (28.4 % faster), its loss at 64 nodes 2.2 % mean idle at the end. The model has no \
         per-task cost (as `cyclesphi`'s per-pixel model); measured on this machine \
         (cornell-box 128², 8 spp, 1 rank × 2 threads) per-pixel tasks cost +4.8 % CPU time \
         (median of 5 alternated runs, ranges overlapping), which the model leaves out. \
         With `--prefetch` guided loses its gain (97.1 % with 16-px tasks, 98.1 % with \
         per-pixel ones): a worker's reserve job is taken from the list before the tail \
         reaches it. Coarser jobs \
         (`rows:4`, `tile:64x64`) lengthen the tail, finer tiles (`tile:32x32`: 64 16-pixel \
         chunks on 24 threads) lose inside the node. Not built, so not modelled: a gather overlapped with the next \
         frame's rendering (what would pass 90 % interactive with half4) and hierarchical \
         gathers.\n\n",
    );
    md
}

/// The simulator label of a `netns_beyond` variant as `ptlab render` takes it
/// (`mpi-master-worker --protocol async --job rows:1 --prefetch` →
/// `mpi-mw-async-rows1-prefetch`), to find its row in `beyond_scaling.csv`.
fn beyond_label(variant: &str) -> Option<String> {
    let words: Vec<&str> = variant.split_whitespace().collect();
    match words.first().copied()? {
        "mpi-master-worker" => {
            let k = words.iter().position(|w| *w == "--protocol")?;
            let protocol = *words.get(k + 1)?;
            let rest: Vec<&str> = words[1..]
                .iter()
                .enumerate()
                .filter(|(i, _)| *i + 1 != k && *i + 1 != k + 1)
                .map(|(_, w)| *w)
                .collect();
            if protocol == "cyclesphi" {
                return (rest.is_empty() || rest == ["--job", "rows:1"])
                    .then(|| "cyclesphi".into());
            }
            let spec = format!("mpi-mw-{protocol} {}", rest.join(" "));
            ptlab::sim::Policy::parse_spec(&spec)
                .ok()
                .map(|p| p.label())
        }
        "mpi-static-rows" => ptlab::sim::Policy::parse_spec(variant)
            .ok()
            .map(|p| p.label()),
        _ => None,
    }
}

/// Issue #14 item 6's claims measured at small scale (`scaling --profile netns-beyond`:
/// 3 emulated hosts, `results/scaling/netns-beyond_beyond.csv`) beside the simulator's
/// number for the same claim at 64–1024 Salomon nodes (`beyond_scaling.csv`): per claim
/// and link, baseline ÷ policy time (> 1: the policy is faster), the median over repeats
/// with the range of the per-repeat ratios, and the simulator's ratio for the same hosts.
/// The claims are those of `netns-beyond_beyond_claims.csv` (the profile's `netns_claims`).
fn beyond_measured(
    sim: &[Row],
    runs: &[Row],
    claim_rows: &[Row],
    findings: &mut Vec<String>,
) -> String {
    // The claims the experiment checks (`netns_claims`), in its order.
    let mut claims: Vec<(String, String)> = Vec::new();
    for r in claim_rows {
        let c = (r["baseline"].clone(), r["policy"].clone());
        if !claims.contains(&c) {
            claims.push(c);
        }
    }
    let mut links: Vec<String> = Vec::new();
    for r in runs {
        if !links.contains(&r["link"]) {
            links.push(r["link"].clone());
        }
    }
    let mut md = String::from(
        "**Measured at small scale** (`scaling --profile netns-beyond`, \
         `results/scaling/netns-beyond_beyond.csv`): `cornell-box` at 96², 3 emulated hosts \
         (`scripts/netns-cluster`: a master that does not render and 2 single-threaded \
         workers; `mpi-static-rows` renders on all 3), offline 16 spp, interactive the \
         median of 16 one-spp frames, on three links; each run beside the simulator given \
         the same hosts (α measured, β the rate). *Ratio* is baseline time ÷ policy time \
         (> 1: the policy is faster), per repeat (repeat i's baseline ÷ repeat i's policy): \
         the median over repeats, with the smallest and largest in brackets. \
         The simulated ratios at 64, 256 and 1024 nodes are the Salomon tables' above.\n\n\
         | claim: baseline → policy | simulated ratio, 64 / 256 / 1024 nodes | link | α measured (µs) | repeats | measured ratio | simulated ratio, same hosts |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let median = |v: &mut Vec<f64>| -> f64 {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n == 0 {
            f64::NAN
        } else if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    for (base, policy) in &claims {
        let (Some(bl), Some(pl)) = (beyond_label(base), beyond_label(policy)) else {
            continue;
        };
        let mode = if bl.starts_with("mpi-static-rows") {
            "interactive"
        } else {
            "offline"
        };
        let at = |label: &str, n: &str| {
            sim.iter()
                .find(|r| r["scheduler"] == label && r["mode"] == mode && r["nodes"] == n)
                .map(|r| num(r, "wall_s"))
        };
        let simulated: Vec<String> = ["64", "256", "1024"]
            .iter()
            .map(|n| match (at(&bl, n), at(&pl, n)) {
                (Some(b), Some(p)) => format!("{:.2}×", b / p),
                _ => "–".into(),
            })
            .collect();
        let mut first = true;
        for link in &links {
            let of = |variant: &str| -> Vec<&Row> {
                let mut v: Vec<&Row> = runs
                    .iter()
                    .filter(|r| &r["link"] == link && r["scheduler"] == variant)
                    .collect();
                v.sort_by_key(|r| r["repeat"].parse::<u32>().unwrap_or(0));
                v
            };
            let (rb, rp) = (of(base), of(policy));
            if rb.is_empty() || rp.is_empty() {
                continue;
            }
            // Repeat i's baseline ÷ repeat i's policy (measured and simulated).
            let paired = |col: &str| -> Vec<f64> {
                rb.iter()
                    .filter_map(|b| {
                        rp.iter()
                            .find(|p| p["repeat"] == b["repeat"])
                            .map(|p| num(b, col) / num(p, col))
                    })
                    .collect()
            };
            let mut ratios = paired("measured_s");
            let measured = median(&mut ratios);
            let simulated_here = median(&mut paired("simulated_s"));
            let alpha = 1e6 * num(rb[0], "latency_s");
            let n = ratios.len();
            let lo = ratios.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = ratios.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            md.push_str(&format!(
                "| {} | {} | {link} | {alpha:.0} | {n} | {measured:.2}× [{lo:.2}, {hi:.2}] | {simulated_here:.2}× |\n",
                if first {
                    format!("`{bl}` → `{pl}`")
                } else {
                    String::new()
                },
                if first {
                    simulated.join(" / ")
                } else {
                    String::new()
                },
            ));
            if first {
                findings.push(format!(
                    "Beyond CyclesPhi, `{bl}` → `{pl}` ({mode}), time ratio baseline ÷ \
                     policy: simulated {} at 64 / 256 / 1024 Salomon nodes; measured on 3 \
                     emulated hosts ({link}) {measured:.2}× [{lo:.2}, {hi:.2}] over {n} repeats \
                     (simulated there {simulated_here:.2}×).",
                    simulated.join(" / ")
                ));
            }
            first = false;
        }
    }
    md.push_str(
        "\nEvery run renders the same 16 samples per pixel and its film hash is the same (the \
         experiment checks it). *Guided at small scale*: for 2 workers and 96-pixel rows \
         `--job guided` (MIN 16 px) makes 98 jobs to `rows:1`'s 96 — only the last row \
         splits — so here it gains nothing and costs at most two extra round trips (the \
         last claim's ratios are that and the repeats' noise); the 64-node tail it is for does not \
         exist at 2 workers, and its measured gain over CyclesPhi's protocol is async's. At \
         64 and 256 Salomon nodes its *time* is 12 % above CyclesPhi's although its \
         efficiency is higher: ptlab's ranks render a job in 16-pixel tasks, CyclesPhi's \
         client pixel by pixel (548.6 s against 486.8 s on one node). *The α column* is the \
         measured MPI half round trip the simulator is given: the delays are \
         `scripts/netns-relay.c`'s relays, which run at the experiment's `nice 19`, so on a \
         loaded machine a delayed link's α can be far above its nominal delay (2.9–8 ms \
         at load ≈ 8 on 2026-12-18, against 86–230 µs in quieter runs); the same-host \
         ratios follow the slow link (each of CyclesPhi's rounds of four collectives pays \
         it). *Why the simulator \
         ties half4 and u8 at 200 µs / 1 Gbit* (not a bug): a worker's frame contribution \
         is 24.5 KB (half4) or 9.2 KB (u8), 0.20 or 0.07 ms through the root's 2 Gbit/s of \
         ingress, and the model's frame ends at the later of the last contribution's \
         arrival and the root's own rows (`static_rows_frames`: rank 0 renders a third of \
         the rows too); when the root's rows finish last the bytes are hidden and the \
         formats tie, and they can differ by at most 0.12 ms in a frame of 9 ms or more. The \
         measured gain is a per-message cost over UCX's TCP transport that grows with the \
         message (≈ 18 ms more per frame for half4's 24.5 KB contributions at load ≈ 8–9 on \
         2026-12-17; the formats are alike over shared memory), which the α–β network \
         model (`sim/network.rs`) does not contain.\n\n",
    );
    md
}

/// The network model against emulated hosts (`scaling --profile netns`, issue #14 item 4):
/// per protocol and link, the runs' simulated-vs-measured wall-time errors and whether
/// the messages and bytes agree.
fn netns_section(rows: &[Row], findings: &mut Vec<String>) -> String {
    let loads: Vec<f64> = rows
        .iter()
        .filter_map(|r| r["loadavg"].split_whitespace().next()?.parse().ok())
        .collect();
    let load = format!(
        "{:.1}–{:.1}",
        loads.iter().cloned().fold(f64::INFINITY, f64::min),
        loads.iter().cloned().fold(0.0, f64::max)
    );
    let mut md = format!(
        "### The network model against emulated hosts\n\n\
         `scaling --profile netns` (`results/scaling/netns_links.csv`, figure \
         `figures/scaling_netns_measured_vs_simulated.svg`): `cornell-box` at 64², 32 spp, \
         `--job rows:4`, 2–4 ranks (1–3 single-threaded workers), one rank per emulated host \
         (`scripts/netns-cluster`, TCP over veths), at each tbf rate; each run is set beside \
         the simulator given its own job durations (its `--stats` units as the cost map), \
         α = half the 10th-percentile MPI round trip of 8 bytes between two hosts \
         (`scripts/netns-pingpong.c`; the median under load measures the CPU scheduler, not \
         the link: docs/mpi.md) and β = the rate. \
         Links: tbf rates at the veths' native latency, and issue #14's latency points — \
         FDR-like (the lowest latency this machine gives: the veths' at a 56 Gbit tbf, for \
         InfiniBand's 2 µs), 50 µs / 10 Gbit and 200 µs / 1 Gbit. This machine's kernel has \
         no `sch_netem`, so the delays are `scripts/netns-relay.c`'s (a relay between two \
         TAPs holding what each host sends, running SCHED_FIFO so that frames do not wait \
         for a core behind the ranks); the simulator is given the α the ping-pong \
         measures (the α column), not the nominal delay. Runs at load {load} (the \
         `loadavg` column of the CSV, at each run's start). Messages and bytes are the workers' payload as `CommStats` counts \
         it; *veth* is what the hosts' links carried (headers, scene broadcast, start-up).\n\n\
         *Best of repeats*: per rank count the faster repeat (the experiment's timing \
         convention: other processes only add time) against its own prediction.\n\n\
         | protocol | link | α (µs) | runs | time error median | largest abs. error | best of repeats: largest | messages = simulated | bytes = simulated | rounds (measured) | veth ÷ payload |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    let mut groups: Vec<(String, String)> = Vec::new();
    for r in rows {
        let k = (r["scheduler"].clone(), r["link"].clone());
        if !groups.contains(&k) {
            groups.push(k);
        }
    }
    let mut worst: BTreeMap<String, f64> = BTreeMap::new();
    let mut worst_best: BTreeMap<String, f64> = BTreeMap::new();
    let (mut round_ms, mut results_bytes, mut cyclesphi_runs) = (Vec::new(), Vec::new(), 0usize);
    for (sched, link) in &groups {
        let g: Vec<&Row> = rows
            .iter()
            .filter(|r| &r["scheduler"] == sched && &r["link"] == link)
            .collect();
        let mut errs: Vec<f64> = g.iter().map(|r| num(r, "time_error")).collect();
        errs.sort_by(f64::total_cmp);
        let med = errs.get(errs.len() / 2).copied().unwrap_or(f64::NAN);
        let max = errs.iter().fold(0.0f64, |a, e| a.max(e.abs()));
        let proto = sched
            .trim_start_matches("mpi-master-worker(")
            .split(',')
            .next()
            .unwrap_or(sched)
            .to_string();
        // Per rank count, the faster repeat.
        let mut fastest: BTreeMap<&str, &Row> = BTreeMap::new();
        for r in &g {
            let e = fastest.entry(r["ranks"].as_str()).or_insert(r);
            if num(r, "measured_s") < num(e, "measured_s") {
                *e = r;
            }
        }
        let best_max = fastest
            .values()
            .fold(0.0f64, |a, r| a.max(num(r, "time_error").abs()));
        let w = worst.entry(proto.clone()).or_default();
        *w = w.max(max);
        let wb = worst_best.entry(proto.clone()).or_default();
        *wb = wb.max(best_max);
        if proto == "cyclesphi" {
            for r in &g {
                let (rounds, workers) = (num(r, "rounds"), num(r, "ranks") - 1.0);
                round_ms.push(num(r, "measured_s") / rounds * 1e3);
                // CommStats' rule: 4 messages and 24 bytes per worker and round, plus the
                // results (the same in every run).
                if num(r, "messages") == 4.0 * rounds * workers {
                    results_bytes.push(num(r, "bytes") - 24.0 * rounds * workers);
                }
                cyclesphi_runs += 1;
            }
        }
        let same = |a: &str, b: &str| g.iter().filter(|r| r[a] == r[b]).count();
        let rounds: Vec<&str> = g
            .iter()
            .map(|r| {
                if r["rounds"] == "0" {
                    "–"
                } else {
                    r["rounds"].as_str()
                }
            })
            .collect();
        let veth: f64 = g
            .iter()
            .map(|r| num(r, "veth_bytes") / num(r, "bytes"))
            .sum::<f64>()
            / g.len().max(1) as f64;
        let alpha: f64 = g.iter().map(|r| num(r, "latency_s")).sum::<f64>() / g.len().max(1) as f64;
        md.push_str(&format!(
            "| {proto} | {link} | {:.1} | {} | {:+.1} % | {:.1} % | {:.1} % | {}/{} | {}/{} | {} | {:.2} |\n",
            alpha * 1e6,
            g.len(),
            100.0 * med,
            100.0 * max,
            100.0 * best_max,
            same("messages", "simulated_messages"),
            g.len(),
            same("bytes", "simulated_bytes"),
            g.len(),
            rounds.join(", "),
            veth
        ));
    }
    md.push('\n');
    let w = |p: &str| {
        worst
            .get(p)
            .map_or("–".to_string(), |e| format!("{:.1} %", 100.0 * e))
    };
    let wb = |p: &str| {
        worst_best
            .get(p)
            .map_or("–".to_string(), |e| format!("{:.1} %", 100.0 * e))
    };
    // Median time error of a protocol's runs that pass `keep`.
    let med_of = |proto: &str, keep: &dyn Fn(&Row) -> bool| -> String {
        let mut e: Vec<f64> = rows
            .iter()
            .filter(|r| r["scheduler"].starts_with(&format!("mpi-master-worker({proto},")))
            .filter(|r| keep(r))
            .map(|r| num(r, "time_error"))
            .collect();
        e.sort_by(f64::total_cmp);
        e.get(e.len() / 2)
            .map_or("–".into(), |m| format!("{:+.1} %", 100.0 * m))
    };
    let same_results = results_bytes.windows(2).all(|p| p[0] == p[1]);
    let (rmin, rmax) = round_ms
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    md.push_str(&format!(
        "Largest |time error| per protocol over every run (best of repeats): \
         blocking-rounds {} ({}), async {} ({}), cyclesphi {} ({}); target 15 % for the \
         master–worker protocols. `blocking-rounds` and `async`: messages and bytes equal \
         the simulator's in every run; their timings include whatever else ran on the 2 cores \
         (the load above). Median error over the tbf-only \
         links against the delayed ones: blocking-rounds {} / {}, async {} / {}. The delayed \
         links used to be the worse ones (−19 % and −25 % for blocking-rounds against −3…−10 % \
         on tbf links, earlier run): the relay, an ordinary process, waited for a core \
         behind the busy-polling ranks and render threads, so a frame's delay was the \
         configured one plus the scheduler's ticks (4 ms at HZ = 250; between-job gaps of \
         blocking-rounds on `delay 200us rate 1gbit`, 2 ranks, 15 gaps: 50–140 ms with an \
         ordinary relay against 17–41 ms with a real-time one, 3 alternated pairs, where \
         α–β predicts ≈ 16 ms; docs/mpi.md has these and the ruled-out candidates: TCP slow \
         start after idle, Nagle, rendezvous, start-up). What is left on every link is the \
         CPU: 2–4 ranks (a busy-polling master and 1–3 render threads) and the load on 2 \
         cores, which the model (a core per rank) does not have. \
         `cyclesphi`: its round count depends on timing, so its counts differ \
         from the simulator's; {} of {cyclesphi_runs} runs follow the rule the simulator \
         counts by (4 messages and 24 bytes per worker and round, plus the results{}). Its \
         measured rounds last {rmin:.1}–{rmax:.0} ms where the model's last tens of \
         microseconds: on 2 shared cores each rank's spinning communication thread waits \
         for a core (2–4 of them beside 1–3 render threads), so the CPU, not the link, sets \
         its round time here — which the model (a core per thread) does not have — and the \
         model under-predicts its wall time. Its validation is therefore read at 2 ranks only \
         (one client: the master's and the client's communication threads beside one render \
         thread, 3 busy threads on 2 cores, the least oversubscribed setup this machine \
         has): median error {} at 2 ranks against {} at 3–4 ranks (5 and 7 busy threads); \
         the simulator is not given the core count (a round that waits for a core share of \
         the scheduler's rotation is not modelled).\n\n",
        w("blocking-rounds"),
        wb("blocking-rounds"),
        w("async"),
        wb("async"),
        w("cyclesphi"),
        wb("cyclesphi"),
        med_of("blocking-rounds", &|r| !r["link"].contains("delay")),
        med_of("blocking-rounds", &|r| r["link"].contains("delay")),
        med_of("async", &|r| !r["link"].contains("delay")),
        med_of("async", &|r| r["link"].contains("delay")),
        results_bytes.len(),
        if same_results && !results_bytes.is_empty() {
            format!(": {:.0} bytes in every run", results_bytes[0])
        } else {
            String::new()
        },
        med_of("cyclesphi", &|r| r["ranks"] == "2"),
        med_of("cyclesphi", &|r| r["ranks"] != "2"),
    ));
    findings.push(format!(
        "Network model on emulated hosts (tbf 20 Mbit–56 Gbit at the veths' latency, and \
         50 µs / 10 Gbit, 200 µs / 1 Gbit through scripts/netns-relay.c, α measured): \
         largest wall-time error blocking-rounds {} ({} best of repeats), async {} ({}) \
         against a 15 % target, cyclesphi {} (CPU-bound rounds on 2 cores); messages and \
         bytes exact for blocking-rounds and async.",
        w("blocking-rounds"),
        wb("blocking-rounds"),
        w("async"),
        wb("async"),
        w("cyclesphi")
    ));
    md
}
