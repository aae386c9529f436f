//! `ptlab info`: what a scene contains.

use anyhow::Result;
use std::path::Path;

pub fn info(scene: &Path, define: &[String]) -> Result<()> {
    let defines = super::parse_defines(define)?;
    let desc = ptlab::scene::load(scene, &defines)?;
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
    println!("spheres      {}", desc.spheres.len());
    println!("bsdfs        {}", desc.bsdfs.len());
    println!("emitters     {}", desc.emitters.len());
    Ok(())
}
