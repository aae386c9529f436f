//! `ptlab info`: what a scene contains.

use anyhow::Result;
use std::path::Path;

pub fn info(scene: &Path, define: &[String]) -> Result<()> {
    let defines = super::parse_defines(define)?;
    let desc = ptlab::scene::load(scene, &defines)?;
    for w in &desc.warnings {
        eprintln!("warning: {w}");
    }
    println!("scene        {}", scene.display());
    println!("content hash {:016x}", desc.content_hash);
    println!(
        "film         {}x{} {:?}",
        desc.film.width, desc.film.height, desc.film.filter
    );
    println!("spp          {} ({})", desc.spp, desc.sampler);
    println!(
        "integrator   path max_depth={} rr_depth={} hide_emitters={}",
        desc.integrator.max_depth, desc.integrator.rr_depth, desc.integrator.hide_emitters
    );
    println!(
        "meshes       {} ({} triangles)",
        desc.meshes.len(),
        desc.triangle_count()
    );
    let inst: Vec<_> = desc
        .meshes
        .iter()
        .filter(|m| m.name.starts_with(ptlab::scene::INSTANCE_PREFIX))
        .collect();
    if !inst.is_empty() {
        let tris: usize = inst.iter().map(|m| m.indices.len()).sum();
        let bytes: usize = inst
            .iter()
            .map(|m| {
                m.positions.len() * 12
                    + m.normals.len() * 12
                    + m.uvs.len() * 8
                    + m.indices.len() * 12
            })
            .sum();
        println!(
            "instanced    {} meshes flattened from shapegroups ({tris} triangles, {bytes} bytes of mesh data)",
            inst.len()
        );
    }
    println!("spheres      {}", desc.spheres.len());
    println!("bsdfs        {}", desc.bsdfs.len());
    println!("emitters     {}", desc.emitters.len());
    Ok(())
}
