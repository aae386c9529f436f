//! Agreement of ptlab with Mitsuba 3.9.1 on Mitsuba's documentation scene suite
//! (mitsuba-renderer/mitsuba-data `docs/scenes/`), read in place from
//! `$PTLAB_EXTERNAL_SCENES/mitsuba-data` when that folder exists (skips, saying so,
//! otherwise).
//!
//! References: `data/references/mitsuba-docs/<scene>.exr` (+ `_stderr.exr`, `.json`), made by
//! `scripts/docs_references.py` — `llvm_ad_rgb`, the scene's own integrator, sampler and
//! filter, the film shrunk to a longest side of 64 px in a temporary copy of the suite,
//! independent passes with distinct seeds whose spread gives the per-pixel standard error.
//!
//! Property held: every in-scope scene that ptlab loads, rendered at the reference's
//! resolution (the same film override, [`SceneDesc::apply_render_overrides`]) with the
//! scene's integrator settings and the independent sampler, agrees with Mitsuba up to noise
//! — per-channel image means within 4σ (σ from both images' per-pixel standard errors) and
//! not both 1 % and 3σ off, at most 5 % of 8×8 block-channels beyond 4σ and none beyond 7σ.
//! These are looser than `tests/mitsuba_agreement.rs`'s (1 %, 1 % of blocks, 6σ) because
//! [`calibration_renders_agree`] showed those flag Mitsuba against itself here: a second,
//! independent 256-spp Mitsuba render had 1.4–2.8 % of block-channels beyond 4σ
//! (dielectric glass, shiny plastic, anisotropic aluminium: heavy-tailed highlights, and a
//! standard error estimated from 16 passes), a worst block of 5.7σ, and a 1.07 % (2.7σ)
//! mean difference on the dark spot-light scene. The calibration test holds the criteria
//! to never flagging those renders.
//!
//! A scene that legitimately cannot agree yet is in [`DISAGREES`] with its measured numbers
//! and the reason; the test fails when a listed scene starts agreeing, so the list stays
//! true. Scenes that do not load are the business of `tests/mitsuba_docs.rs` (its `WAITING`
//! list); here they are reported and skipped, so they are compared as soon as they load.
//!
//! The `aov` scene's reference is multichannel (every channel of Mitsuba's film, by name);
//! besides its RGB, each channel group (`<inner>.RGB`, `<inner>.A`, each AOV) is compared
//! by the same criteria, with a floor on the standard error for near-deterministic
//! channels ([`compare_aovs`]), and gets its own row `scene[group]` in the table and CSV.
//!
//! The test prints the table (scene, mean difference, worst block z) and writes it to
//! `reports/results/mitsuba-docs/agreement.csv` (deterministic: same build ⇒ same file).

mod common;

use ptlab::film::exr_io;
use ptlab::metrics::{Comparison, Inputs, compare};
use ptlab::sampler::Independent;
use rayon::prelude::*;
use std::path::Path;

/// Samples per pixel ptlab renders a scene with, unless [`SPP_OVERRIDES`] says otherwise.
const SPP: u32 = 256;

/// Scenes rendered at more samples per pixel: heavy-tailed noise whose per-pixel standard
/// errors are themselves unreliable at 256 spp. None now.
///
/// Veach's MIS scene (`integrator_direct_lum` / `_both`) was listed as disagreeing (worst
/// block 7.6σ at 256 spp, 19.3σ and 20 % of blocks beyond 4σ at 4096 spp: bias, not
/// noise). The cause was the film override, not the emitter sampling: its sensor has
/// `fov_axis="smaller"` on 768×512, and the 64×43 reference film has another aspect
/// (1.488), for which Mitsuba recomputes the horizontal fov while ptlab kept the one of the
/// original aspect (`Camera::set_resolution` now recomputes it). With it, 256 spp, three
/// seeds: worst block 2.3–3.4σ (`_lum`), 2.3–4.1σ (`_both`), means within 1.2σ.
const SPP_OVERRIDES: &[(&str, u32)] = &[];

/// In-scope scenes that load but cannot agree yet: (scene, reason with measured numbers).
///
/// Empty now. `bsdf_blendbsdf.xml` was listed (+4.9 % R, worst block 12.1σ): Mitsuba 3.9.1's
/// `BlendBSDF::sample` returns the mixture's pdf and `eval / pdf` weight, which with the
/// smooth gold conductor as a child loses energy; ptlab returned the chosen child's own
/// sample (see `src/bsdf/blendbsdf.rs`). With a constant weight 0.5, 1024 spp, ptlab was
/// +22 % (R) brighter before and is +0.05 % now.
const DISAGREES: &[(&str, &str)] = &[];

const REFS: &str = "data/references/mitsuba-docs";

fn stem(scene: &str) -> &str {
    scene.strip_suffix(".xml").unwrap_or(scene)
}

/// The agreement criteria; `Ok` when the comparison passes, else why not.
fn verdict(c: &Comparison) -> Result<(), String> {
    let mut why = Vec::new();
    for ch in 0..3 {
        let rel = c.mean_diff[ch] / c.mean_ref[ch];
        let z = c.mean_diff[ch].abs() / c.mean_diff_se[ch];
        if rel.abs() >= 0.01 && z >= 3.0 {
            why.push(format!(
                "channel {ch} mean differs by {:.3} % ({z:.2}σ)",
                100.0 * rel
            ));
        }
        if z >= 4.0 {
            why.push(format!(
                "channel {ch} mean differs by {:.2}σ",
                c.mean_diff[ch] / c.mean_diff_se[ch]
            ));
        }
    }
    if c.block_frac_gt4 > 0.05 {
        why.push(format!(
            "{:.2} % of blocks beyond 4σ",
            100.0 * c.block_frac_gt4
        ));
    }
    if c.block_z_max >= 7.0 {
        why.push(format!("a block is {:.2}σ off", c.block_z_max));
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(why.join("; "))
    }
}

/// One row of `agreement.csv` and of the printed table: `label` (a scene, or
/// `scene[group]` for an aov channel group), its status and note, and the comparison's
/// means and block statistics.
fn push_row(
    csv: &mut String,
    table: &mut String,
    label: &str,
    status: &str,
    (width, height, spp): (u32, u32, u32),
    c: &Comparison,
    note: &str,
) {
    let (rel, z) = mean_summary(c);
    *csv += &format!(
        "{label},{status},{width},{height},{spp},{:.6},{:.6},{:.6},{rel:.4},{z:.3},{:.4},{:.3},{}\n",
        c.mean_ref[0],
        c.mean_ref[1],
        c.mean_ref[2],
        c.block_frac_gt4,
        c.block_z_max,
        note.replace(['\n', ','], " ")
    );
    *table += &format!(
        "{label:<46} {status:>10} {rel:>+9.3} {z:>8.2} {:>7.2}  {note}\n",
        c.block_z_max
    );
}

/// Largest relative channel mean difference (signed, %) and the largest |z| of a channel mean.
fn mean_summary(c: &Comparison) -> (f64, f64) {
    let (mut rel, mut z) = (0.0f64, 0.0f64);
    for ch in 0..3 {
        let r = 100.0 * c.mean_diff[ch] / c.mean_ref[ch];
        if r.abs() > rel.abs() {
            rel = r;
        }
        if c.mean_diff_se[ch] > 0.0 {
            z = z.max((c.mean_diff[ch] / c.mean_diff_se[ch]).abs());
        }
    }
    (rel, z)
}

enum Outcome {
    NoReference(String),
    NotLoaded(String),
    Compared {
        spp: u32,
        width: u32,
        height: u32,
        c: Comparison,
        /// The `aov` integrator's channel groups ([`compare_aovs`]).
        aov: Option<Vec<(String, Comparison)>>,
    },
}

fn render_scene(root: &Path, scene: &str, spp: u32) -> Outcome {
    let refs = Path::new(env!("CARGO_MANIFEST_DIR")).join(REFS);
    let ref_path = refs.join(format!("{}.exr", stem(scene)));
    let reference = match exr_io::read_rgb(&ref_path) {
        Ok(r) => r,
        Err(e) => return Outcome::NoReference(e.to_string()),
    };
    let ref_se = exr_io::read_rgb(&refs.join(format!("{}_stderr.exr", stem(scene)))).unwrap();
    let (w, h) = (reference.width, reference.height);
    let mut desc = match ptlab::scene::mitsuba::load(&root.join("docs/scenes").join(scene), &[]) {
        Ok(d) => d,
        Err(e) => return Outcome::NotLoaded(e.to_string()),
    };
    desc.apply_render_overrides(Some((w, h)), None);
    let scene_built = common::build_scene(desc).unwrap();
    let sampler = Independent::new(12345);
    let film = common::render(&scene_built, &sampler, spp, 1);
    assert_eq!(film.dropped(), 0, "{scene}: non-finite samples");
    let test = film.to_rgb();
    let test_se = film.to_stderr_rgb();
    let c = compare(&Inputs {
        width: w,
        height: h,
        test: &test,
        reference: &reference.pixels,
        test_stderr: Some(&test_se),
        ref_stderr: Some(&ref_se.pixels),
    })
    .unwrap();
    let aov = ptlab::kernel::aov::render_aovs(&scene_built, &sampler, 0..spp, 1)
        .unwrap()
        .map(|aovs| {
            let desc = scene_built.integrator().aov.as_ref().unwrap();
            compare_aovs(&refs, scene, desc, &test, &test_se, &aovs)
        });
    Outcome::Compared {
        spp,
        width: w,
        height: h,
        c,
        aov,
    }
}

/// Compares one group of up to three channels (row-major values each) by
/// [`ptlab::metrics::compare`], padding to three by repeating the last channel, with the
/// standard-error floor explained at [`compare_aovs`] added to the test's.
fn compare_group(
    w: u32,
    h: u32,
    test: &[Vec<f32>],
    test_se: &[Vec<f32>],
    reference: &[Vec<f32>],
    ref_se: &[Vec<f32>],
) -> Comparison {
    let triplets = |chans: &[Vec<f32>]| -> Vec<[f32; 3]> {
        (0..(w * h) as usize)
            .map(|p| std::array::from_fn(|k| chans[k.min(chans.len() - 1)][p]))
            .collect()
    };
    let floored: Vec<Vec<f32>> = test_se
        .iter()
        .zip(reference)
        .map(|(se, r)| {
            let floor = 1e-4 * r.iter().fold(0f32, |m, v| m.max(v.abs()));
            se.iter().map(|s| s.hypot(floor)).collect()
        })
        .collect();
    compare(&Inputs {
        width: w,
        height: h,
        test: &triplets(test),
        reference: &triplets(reference),
        test_stderr: Some(&triplets(&floored)),
        ref_stderr: Some(&triplets(ref_se)),
    })
    .unwrap()
}

/// The `aov` integrator's channel groups compared with Mitsuba's multichannel reference:
/// (group, comparison) for `R,G,B`'s copy `<inner>.R,G,B`, `<inner>.A` and each AOV, every
/// group by [`verdict`]. Groups of one or two channels are padded to three by repeating
/// their last channel (the criteria are per channel, so the repeat changes nothing).
///
/// The test's per-pixel standard error gets a floor, in quadrature, of 1e-4 × the channel's
/// largest |value| in the reference: positions, normals and depths are near-deterministic
/// (a pixel inside a flat surface has a normal of standard error 0 in both renderers), so
/// without it two float32 renderings of the same hit point, which differ by a few ulp, would
/// be "infinitely many σ" apart. 1e-4 is ~100× float32 rounding at the channel's scale and far
/// below a real error (a tenth of a pixel's camera shift moves depth here by ~1e-2).
fn compare_aovs(
    refs: &Path,
    scene: &str,
    desc: &ptlab::kernel::aov::AovDesc,
    rgb: &[[f32; 3]],
    rgb_se: &[[f32; 3]],
    aovs: &ptlab::film::channels::ChannelFilm,
) -> Vec<(String, Comparison)> {
    let reference = exr_io::read_channels(&refs.join(format!("{}.exr", stem(scene)))).unwrap();
    let ref_se = exr_io::read_channels(&refs.join(format!("{}_stderr.exr", stem(scene)))).unwrap();
    let (names, test) = ptlab::kernel::aov::assemble(desc, rgb, aovs, false);
    let (_, test_se) = ptlab::kernel::aov::assemble(desc, rgb_se, aovs, true);
    let (w, h) = (aovs.width, aovs.height);
    // Groups of channel indices into `names`, after the leading R, G, B (compared above).
    let mut groups: Vec<(String, Vec<usize>)> = vec![
        (format!("{}.RGB", desc.inner), vec![3, 4, 5]),
        (format!("{}.A", desc.inner), vec![6]),
    ];
    let mut next = 7;
    for a in &desc.aovs {
        let n = a.ty.suffixes().len();
        groups.push((a.name.clone(), (next..next + n).collect()));
        next += n;
    }
    assert_eq!(next, names.len());
    let get = |img: &exr_io::ChannelImage, name: &str| -> Vec<f32> {
        img.channel(name)
            .unwrap_or_else(|| panic!("{scene}: the reference has no channel {name}"))
            .to_vec()
    };
    groups
        .into_iter()
        .map(|(group, idx)| {
            let r: Vec<Vec<f32>> = idx.iter().map(|&i| get(&reference, &names[i])).collect();
            let rs: Vec<Vec<f32>> = idx.iter().map(|&i| get(&ref_se, &names[i])).collect();
            let t: Vec<Vec<f32>> = idx.iter().map(|&i| test[i].clone()).collect();
            let ts: Vec<Vec<f32>> = idx.iter().map(|&i| test_se[i].clone()).collect();
            let c = compare_group(w, h, &t, &ts, &r, &rs);
            (group, c)
        })
        .collect()
}

/// Writes `text` to `path` through a temporary file and a rename.
fn write_atomic(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

#[test]
fn documentation_scenes_agree_with_mitsuba() {
    let Some(root) = common::mitsuba_docs_suite() else {
        eprintln!(
            "PTLAB_EXTERNAL_SCENES/mitsuba-data not present: skipping the documentation suite"
        );
        return;
    };
    let scenes = common::mitsuba_docs_in_scope(&root);
    let listed = DISAGREES.iter().map(|(s, _)| *s);
    for s in listed.chain(SPP_OVERRIDES.iter().map(|(s, _)| *s)) {
        assert!(
            scenes.iter().any(|x| x == s),
            "{s} is listed but not an in-scope scene"
        );
    }
    let outcomes: Vec<(String, Outcome)> = scenes
        .par_iter()
        .map(|s| {
            let spp = SPP_OVERRIDES
                .iter()
                .find(|(x, _)| x == s)
                .map_or(SPP, |(_, n)| *n);
            (s.clone(), render_scene(&root, s, spp))
        })
        .collect();

    let mut csv = String::from(
        "scene,status,width,height,spp,mean_ref_r,mean_ref_g,mean_ref_b,\
         mean_diff_max_pct,mean_diff_z_max,block_frac_gt4,block_z_max,note\n",
    );
    let mut table = format!(
        "{:<46} {:>10} {:>9} {:>8} {:>7}  {}\n",
        "scene", "status", "Δmean %", "z(mean)", "z(blk)", "note"
    );
    let (mut agree, mut problems, mut not_loaded) = (0, Vec::new(), 0);
    for (scene, outcome) in &outcomes {
        let listed = DISAGREES.iter().find(|(s, _)| s == scene);
        match outcome {
            Outcome::NoReference(e) => {
                problems.push(format!(
                    "{scene}: no reference ({e}); make it with `scripts/docs_references.py {scene}`"
                ));
                csv += &format!("{scene},no reference,,,,,,,,,,,\n");
                table += &format!("{scene:<46} {:>10}\n", "no ref");
            }
            Outcome::NotLoaded(e) => {
                not_loaded += 1;
                let note = e.replace(['\n', ','], " ");
                csv += &format!("{scene},not loaded,,,,,,,,,,,{note}\n");
                table += &format!("{scene:<46} {:>10}  {note}\n", "not loaded");
                if listed.is_some() {
                    problems.push(format!("{scene} is in DISAGREES but does not load"));
                }
            }
            Outcome::Compared {
                spp,
                width,
                height,
                c,
                aov,
            } => {
                let v = verdict(c);
                let (rel, _) = mean_summary(c);
                let status = match (&v, listed) {
                    (Ok(()), None) => {
                        agree += 1;
                        "agrees"
                    }
                    (Ok(()), Some(_)) => {
                        problems.push(format!(
                            "{scene} agrees now (Δmean {rel:+.3} %, block z {:.2}): \
                             remove it from DISAGREES",
                            c.block_z_max
                        ));
                        "agrees"
                    }
                    (Err(why), None) => {
                        problems.push(format!("{scene}: {why}"));
                        "FLAGGED"
                    }
                    (Err(_), Some(_)) => "disagrees",
                };
                let note = match (&v, listed) {
                    (_, Some((_, reason))) => reason.to_string(),
                    (Err(why), None) => why.clone(),
                    _ => String::new(),
                };
                push_row(
                    &mut csv,
                    &mut table,
                    scene,
                    status,
                    (*width, *height, *spp),
                    c,
                    &note,
                );
                // The `aov` integrator's other channel groups, one row each
                // (`scene[group]`), by the same criteria.
                for (group, c) in aov.iter().flatten() {
                    let v = verdict(c);
                    let label = format!("{scene}[{group}]");
                    let (status, note) = match &v {
                        Ok(()) => ("agrees", String::new()),
                        Err(why) => {
                            problems.push(format!("{label}: {why}"));
                            ("FLAGGED", why.clone())
                        }
                    };
                    push_row(
                        &mut csv,
                        &mut table,
                        &label,
                        status,
                        (*width, *height, *spp),
                        c,
                        &note,
                    );
                }
            }
        }
    }
    eprintln!("{table}");
    eprintln!(
        "documentation suite: {agree} of {} in-scope scenes agree, {} listed as disagreeing, \
         {not_loaded} do not load",
        scenes.len(),
        DISAGREES.len()
    );
    write_atomic(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/results/mitsuba-docs/agreement.csv"),
        &csv,
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Property: the agreement criteria do not flag Mitsuba against itself. Each image in
/// `data/references/mitsuba-docs/calibration/` is a second, independent Mitsuba render of a
/// scene (`scripts/docs_references.py --calibration`: distinct seeds, the sample count the
/// test gives ptlab), compared with that scene's reference by [`verdict`]; none may be
/// flagged. Needs only the committed images, not the suite.
#[test]
fn calibration_renders_agree() {
    let refs = Path::new(env!("CARGO_MANIFEST_DIR")).join(REFS);
    let mut names: Vec<String> = std::fs::read_dir(refs.join("calibration"))
        .expect("data/references/mitsuba-docs/calibration/")
        .filter_map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.strip_suffix(".json").map(str::to_string)
        })
        .collect();
    names.sort();
    assert!(names.len() >= 5, "only {} calibration renders", names.len());
    let mut flagged = Vec::new();
    for name in &names {
        let read = |dir: &Path, suffix: &str| {
            exr_io::read_rgb(&dir.join(format!("{name}{suffix}.exr"))).unwrap()
        };
        let (cal, cal_se) = (
            read(&refs.join("calibration"), ""),
            read(&refs.join("calibration"), "_stderr"),
        );
        let (reference, ref_se) = (read(&refs, ""), read(&refs, "_stderr"));
        let c = compare(&Inputs {
            width: reference.width,
            height: reference.height,
            test: &cal.pixels,
            reference: &reference.pixels,
            test_stderr: Some(&cal_se.pixels),
            ref_stderr: Some(&ref_se.pixels),
        })
        .unwrap();
        let (rel, z) = mean_summary(&c);
        eprintln!(
            "calibration {name}: Δmean {rel:+.3} % ({z:.2}σ), block z max {:.2}",
            c.block_z_max
        );
        if let Err(why) = verdict(&c) {
            flagged.push(format!("{name}: {why}"));
        }
        // A multichannel (`aov`) reference: every other channel too, in groups of up to
        // three sharing a prefix (`nn.X, nn.Y, nn.Z`), by the same criteria and floor.
        let chans = |dir: &Path, suffix: &str| {
            exr_io::read_channels(&dir.join(format!("{name}{suffix}.exr"))).unwrap()
        };
        let reference = chans(&refs, "");
        if reference.channels.len() > 3 {
            let (ref_se, cal, cal_se) = (
                chans(&refs, "_stderr"),
                chans(&refs.join("calibration"), ""),
                chans(&refs.join("calibration"), "_stderr"),
            );
            let mut groups: Vec<(String, Vec<String>)> = Vec::new();
            for (ch, _) in &reference.channels {
                if ["R", "G", "B"].contains(&ch.as_str()) {
                    continue;
                }
                let prefix = ch
                    .rsplit_once('.')
                    .map_or(ch.as_str(), |(p, _)| p)
                    .to_string();
                match groups.last_mut() {
                    Some((p, g)) if *p == prefix && g.len() < 3 => g.push(ch.clone()),
                    _ => groups.push((prefix, vec![ch.clone()])),
                }
            }
            for (prefix, group) in groups {
                let take = |img: &exr_io::ChannelImage| -> Vec<Vec<f32>> {
                    group
                        .iter()
                        .map(|ch| {
                            img.channel(ch)
                                .unwrap_or_else(|| panic!("{name}: no channel {ch}"))
                                .to_vec()
                        })
                        .collect()
                };
                let c = compare_group(
                    reference.width,
                    reference.height,
                    &take(&cal),
                    &take(&cal_se),
                    &take(&reference),
                    &take(&ref_se),
                );
                let (rel, z) = mean_summary(&c);
                eprintln!(
                    "calibration {name}[{}]: Δmean {rel:+.3} % ({z:.2}σ), block z max {:.2}",
                    group.join(","),
                    c.block_z_max
                );
                if let Err(why) = verdict(&c) {
                    flagged.push(format!("{name}[{prefix}]: {why}"));
                }
            }
        }
    }
    assert!(
        flagged.is_empty(),
        "Mitsuba flagged against itself:\n{}",
        flagged.join("\n")
    );
}
