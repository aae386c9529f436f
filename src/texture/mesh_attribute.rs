//! Mitsuba 3's `mesh_attribute` (`src/textures/mesh_attribute.cpp`): the value of a
//! `vertex_*` or `face_*` mesh attribute at the hit, times `scale`. Its evaluation is
//! [`Texture::MeshAttribute`]'s arm of the enum dispatch (it reads the hit's interpolated
//! [`super::AttributeValues`] slot); this module reads its parameters.

use super::Texture;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

/// `mesh_attribute.cpp`'s parameters: `name` (required, `vertex_*` or `face_*`), `scale`
/// 1. The name gets one of the scene's attribute slots ([`Builder::attribute_slot`]).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Texture> {
    let Some((name, prop)) = p.string("name")? else {
        return Err(p.err("mesh_attribute: the parameter 'name' has not been specified"));
    };
    if !name.starts_with("vertex_") && !name.starts_with("face_") {
        return Err(p.err_at(
            prop,
            format!(
                "invalid mesh attribute name: must start with either \"vertex_\" or \"face_\" but was \"{name}\""
            ),
        ));
    }
    let scale = p.float_or("scale", 1.0)? as f32;
    let slot = b.attribute_slot(p, name)?;
    Ok(Texture::MeshAttribute {
        name: name.to_string(),
        slot,
        scale,
    })
}
