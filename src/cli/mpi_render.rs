//! `ptlab render --scheduler mpi-*` (feature `mpi`): rank 0 loads and broadcasts the
//! scene, all ranks render, rank 0 writes the outputs.

use super::render::{RenderArgs, default_checkpoint};
use super::{aov_pass, parse_defines, write_images, write_stats};
use anyhow::Result;
use ptlab::provenance::RenderProvenance;
use ptlab::scene::{self, Scene};
use std::time::Instant;

/// `--scheduler mpi-*`: rank 0 loads and broadcasts the scene, all ranks render, rank 0
/// writes the outputs. Any failure ends every rank with a message naming the rank.
pub fn mpi_render(args: RenderArgs) -> Result<()> {
    use ptlab::sched::mpi::{self as pmpi, Mpi, master_worker, static_rows};
    let hint = if args.sched.scheduler == "mpi-master-worker" && args.checkpoint_every.is_some() {
        let ckpt = args
            .checkpoint
            .clone()
            .unwrap_or_else(|| default_checkpoint(&args.output));
        format!(
            "Rank 0's last periodic checkpoint is {0}; continue with the same command plus \
             `--resume {0}`",
            ckpt.display()
        )
    } else {
        "No periodic checkpoint was kept (`--checkpoint-every SECONDS` keeps one).".into()
    };
    pmpi::supervisor::supervise(&hint);
    let mpi = Mpi::init()?;
    let defines = parse_defines(&args.define)?;
    let (desc, bcast) = pmpi::broadcast::scene(&mpi, || {
        let mut d = scene::load(&args.scene, &defines)?;
        for w in &d.warnings {
            eprintln!("warning: {w}");
        }
        args.apply_overrides(&mut d);
        ptlab::film::check_memory(d.film.width, d.film.height)?;
        Ok(d)
    });
    let desc = match desc {
        Ok(d) => d,
        Err(msg) => mpi.fail_collectively(&msg),
    };
    let spp = args.spp.unwrap_or(desc.spp).max(1);
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let scene_hash = format!("{:016x}", desc.content_hash);
    let scene_sampler = (desc.sampler.clone(), desc.sampler_params.clone());
    let mut scene =
        Scene::build_with(desc, args.accel).unwrap_or_else(|e| mpi.fail(&e.to_string()));
    scene.set_kernel_mode(args.kernel);
    scene.set_stream_min_samples(args.stream_min_samples);
    let frames = args.frames.unwrap_or(spp);
    let total_spp = if args.sched.scheduler == "mpi-static-rows" {
        frames
    } else {
        spp
    };
    let sampler = args
        .build_sampler(
            (&scene_sampler.0, &scene_sampler.1),
            total_spp,
            scene.camera().width,
            scene.camera().height,
        )
        .unwrap_or_else(|e| mpi.fail(&format!("{e:#}")));
    let t = Instant::now();
    let seed = args.effective_seed(&scene_sampler.1);
    let mut prov = args.provenance(&scene, scene_hash, spp, &sampler, seed);
    prov.ranks = mpi.size as usize;
    let checkpointing = match master_worker_checkpointing(&mpi, &args, &prov) {
        Ok(c) => c,
        Err(msg) => mpi.fail_collectively(&msg),
    };
    let fail = |e: anyhow::Error| -> ! { mpi.fail(&format!("{e:#}")) };
    // Rank 0, after either scheduler: complete the provenance and write the images.
    let finish = |prov: &mut RenderProvenance, film: &ptlab::film::Film, nonfinite: u64| {
        prov.wall_s = t.elapsed().as_secs_f64();
        prov.nonfinite = nonfinite;
        prov.film_hash = format!("{:016x}", film.hash());
        args.check_nonfinite(film).unwrap_or_else(|e| fail(e));
        // The `aov` integrator's AOV pass runs on rank 0 alone: one ray per sample, a
        // small fraction of the render.
        let aov =
            aov_pass(&scene, &sampler, prov.spp_completed, threads).unwrap_or_else(|e| fail(e));
        write_images(
            &args.output,
            args.stderr_out.as_deref(),
            args.png.as_deref(),
            film,
            prov,
            aov.as_ref(),
        )
        .unwrap_or_else(|e| fail(e));
    };
    match args.sched.scheduler.as_str() {
        "mpi-master-worker" => {
            let (protocol, shape) = protocol_and_shape(&args).unwrap_or_else(|e| fail(e));
            let opts = master_worker::Options {
                shape,
                protocol,
                master_renders: args.mpi.master_renders,
                prefetch: args.mpi.prefetch,
                task_px: args.mpi.task_px.map(|n| n as usize),
                threads,
                announce: !args.quiet,
            };
            ptlab::kernel::validate_job(&scene, &sampler, spp).unwrap_or_else(|e| fail(e.into()));
            let out = master_worker::render(&mpi, &scene, &sampler, 0..spp, &opts, checkpointing)
                .unwrap_or_else(|e| fail(e.into()));
            if let Some(out) = out {
                if out.resumed_jobs > 0 && !args.quiet {
                    eprintln!(
                        "resumed {} of {} jobs from {}",
                        out.resumed_jobs,
                        out.units.len() + out.resumed_jobs,
                        args.resume.as_deref().expect("resumed").display()
                    );
                }
                prov.scheduler = format!(
                    "mpi-master-worker(job={}, protocol={}, task_px={}, prefetch={}, master_renders={})",
                    out.shape,
                    opts.protocol.name(),
                    opts.task_px(),
                    opts.prefetch,
                    opts.master_renders
                );
                finish(&mut prov, &out.film, out.kernel.nonfinite);
                if let Some(p) = &args.stats {
                    let v = serde_json::json!({
                        "broadcast": bcast,
                        "run": {"scheduler": prov.scheduler, "ranks": mpi.size, "threads": threads,
                                "wall_ns": out.wall_ns, "kernel": out.kernel, "units": out.units,
                                "rounds": out.rounds},
                        "ranks": out.comm,
                    });
                    write_stats(p, &v, &prov).unwrap_or_else(|e| fail(e));
                }
                // The job is complete: a checkpoint of it (written by this run, or the one
                // resumed from at the same path) is stale and could only mislead.
                let ckpt = args
                    .checkpoint
                    .clone()
                    .unwrap_or_else(|| default_checkpoint(&args.output));
                if out.wrote_checkpoint || args.resume.as_deref() == Some(ckpt.as_path()) {
                    std::fs::remove_file(&ckpt).unwrap_or_else(|e| {
                        fail(anyhow::anyhow!(
                            "{}: cannot remove the checkpoint: {e}",
                            ckpt.display()
                        ))
                    });
                }
                if !args.quiet {
                    eprintln!(
                        "{}: {} ranks x {} threads, {} spp, scene broadcast {} bytes in {:.3} s, render {:.2} s, {:.3} M samples/s, {} non-finite samples dropped",
                        args.output.display(),
                        mpi.size,
                        threads,
                        spp,
                        bcast.bytes,
                        bcast.seconds,
                        prov.wall_s,
                        out.kernel.samples as f64 / prov.wall_s / 1e6,
                        prov.nonfinite
                    );
                }
            }
        }
        "mpi-static-rows" => {
            let format = args
                .mpi
                .frame_format
                .parse()
                .map_err(anyhow::Error::msg)
                .unwrap_or_else(|e| fail(e));
            ptlab::kernel::validate_job(&scene, &sampler, frames)
                .unwrap_or_else(|e| fail(e.into()));
            let layout: static_rows::RowLayout = args
                .mpi
                .rows
                .parse()
                .map_err(anyhow::Error::msg)
                .unwrap_or_else(|e| fail(e));
            let out = static_rows::render(&mpi, &scene, &sampler, frames, format, layout, threads)
                .unwrap_or_else(|e| fail(e.into()));
            if let Some(out) = out {
                prov.scheduler = format!(
                    "mpi-static-rows(frames={frames}, format={format:?}, rows={})",
                    layout.name()
                );
                prov.spp = frames;
                prov.spp_completed = frames;
                finish(&mut prov, &out.film, out.kernel.nonfinite);
                // Nearest-rank percentiles, as the shared-memory interactive mode reports.
                let mut lat: Vec<u64> =
                    out.frame_seconds.iter().map(|s| (s * 1e9) as u64).collect();
                lat.sort_unstable();
                let pct = |p: f64| ptlab::sched::interactive::percentile(&lat, p) as f64 * 1e-9;
                if let Some(p) = &args.stats {
                    let v = serde_json::json!({
                        "broadcast": bcast,
                        "interactive": out,
                        "latency": {"p50": pct(50.0), "p95": pct(95.0), "max": pct(100.0)},
                    });
                    write_stats(p, &v, &prov).unwrap_or_else(|e| fail(e));
                }
                if !args.quiet {
                    eprintln!(
                        "{}: {} ranks x {} threads, {} frames, latency p50 {:.2} ms p95 {:.2} ms max {:.2} ms, {} bytes/frame ({:?}), {} non-finite samples dropped",
                        args.output.display(),
                        mpi.size,
                        threads,
                        frames,
                        pct(50.0) * 1e3,
                        pct(95.0) * 1e3,
                        pct(100.0) * 1e3,
                        out.bytes_per_frame,
                        format,
                        prov.nonfinite
                    );
                }
            }
        }
        other => mpi.fail(&format!(
            "unknown MPI scheduler `{other}` (available: mpi-master-worker, mpi-static-rows)"
        )),
    }
    mpi.finish();
    Ok(())
}

/// Rank 0's checkpoint policy for `mpi-master-worker` (`None` elsewhere and for other
/// schedulers), with the `--resume` checkpoint read and checked against this command's
/// job. Collective: every rank learns whether rank 0 refused the checkpoint, so that all
/// stop together with rank 0's message.
fn master_worker_checkpointing(
    mpi: &ptlab::sched::mpi::Mpi,
    args: &RenderArgs,
    prov: &RenderProvenance,
) -> std::result::Result<Option<ptlab::sched::mpi::master_worker::Checkpointing>, String> {
    use mpi::traits::*;
    use ptlab::checkpoint::JobIdentity;
    use ptlab::sched::mpi::job_checkpoint::JobsCheckpoint;
    let mine = if mpi.rank == 0 && args.sched.scheduler == "mpi-master-worker" {
        (|| -> Result<_> {
            // `render` checked --checkpoint-every before MPI started.
            let every = args.checkpoint_every;
            let (_, shape) = protocol_and_shape(args)?;
            let identity = JobIdentity {
                scene_hash: prov.scene_hash.clone(),
                defines: args.define.clone(),
                sampler: prov.sampler.clone(),
                seed: prov.seed,
                width: prov.width,
                height: prov.height,
                max_depth: prov.max_depth,
                spp: prov.spp,
                crate_version: ptlab::provenance::CRATE_VERSION.into(),
            };
            let resume = match &args.resume {
                Some(r) => {
                    let ck = JobsCheckpoint::read(r)?;
                    ck.check_job(&identity, shape, r)?;
                    Some(ck)
                }
                None => None,
            };
            Ok(Some(ptlab::sched::mpi::master_worker::Checkpointing {
                identity,
                path: args
                    .checkpoint
                    .clone()
                    .unwrap_or_else(|| default_checkpoint(&args.output)),
                every,
                resume,
            }))
        })()
        .map_err(|e| format!("{e:#}"))
    } else {
        Ok(None)
    };
    let mut ok = u8::from(mine.is_ok());
    mpi.world.process_at_rank(0).broadcast_into(&mut ok);
    match mine {
        Err(msg) => Err(msg),
        Ok(_) if ok == 0 => Err("rank 0 refused the checkpoint".into()),
        Ok(c) => Ok(c),
    }
}

/// `--protocol` and `--job` of `mpi-master-worker`; the job shape defaults to the
/// protocol's (one row for `cyclesphi`).
fn protocol_and_shape(
    args: &RenderArgs,
) -> Result<(
    ptlab::sched::mpi::master_worker::Protocol,
    ptlab::sched::mpi::JobShape,
)> {
    let protocol: ptlab::sched::mpi::master_worker::Protocol =
        args.mpi.protocol.parse().map_err(anyhow::Error::msg)?;
    let shape = match &args.mpi.job {
        Some(j) => j.parse().map_err(anyhow::Error::msg)?,
        None => protocol.default_shape(),
    };
    Ok((protocol, shape))
}
