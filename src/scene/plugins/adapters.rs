//! Parameters of the BSDF adapters and textured microfacet roughness (issue 16), kept
//! beside `plugins.rs` so that each plugin reads its own parameters: `bumpmap`
//! (`bumpmap.cpp`), `normalmap` (`normalmap.cpp`), and `alpha`/`alpha_u`/`alpha_v` as
//! textures for `roughconductor` and `roughdielectric` (their constructors read them with
//! `props.texture<Texture>`; `roughplastic` reads a plain float, so it stays a float).

use super::Builder;
use crate::bsdf::{Bsdf, MicrofacetKind};
use crate::scene::props::{Class, Props};
use crate::texture::Texture;

impl Builder<'_> {
    /// `distribution` and the roughness of `roughconductor`/`roughdielectric`: `alpha`
    /// (default 0.1) or both `alpha_u` and `alpha_v`, each a float or a texture (Mitsuba's
    /// `eval_1` of it is the roughness at the hit).
    pub(super) fn microfacet_textures(
        &mut self,
        p: &Props,
    ) -> crate::Result<(MicrofacetKind, Texture, Texture)> {
        let distribution = Self::microfacet_kind(p)?;
        if p.has("alpha_u") || p.has("alpha_v") {
            if !(p.has("alpha_u") && p.has("alpha_v")) {
                return Err(p.err("both 'alpha_u' and 'alpha_v' must be specified"));
            }
            if p.has("alpha") {
                return Err(p.err("specify either 'alpha' or 'alpha_u'/'alpha_v'"));
            }
            let au = self.texture_param(p, "alpha_u", 0.1)?;
            let av = self.texture_param(p, "alpha_v", 0.1)?;
            Ok((distribution, au, av))
        } else {
            let a = self.texture_param(p, "alpha", 0.1)?;
            Ok((distribution, a.clone(), a))
        }
    }

    /// The one nested BSDF of an adapter (`bumpmap`, `normalmap`): Mitsuba's "Only a
    /// single BSDF child object can be specified" / "Exactly one BSDF child object must be
    /// specified".
    fn single_nested_bsdf(&mut self, p: &Props) -> crate::Result<Bsdf> {
        let g = self.g;
        let mut nested = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            if g.objs[c].class != Class::Bsdf {
                continue;
            }
            p.consume(prop);
            if nested.is_some() {
                return Err(p.err_at(prop, "only a single BSDF child object can be specified"));
            }
            nested = Some(self.bsdf(c)?);
        }
        nested.ok_or_else(|| p.err("exactly one BSDF child object must be specified"))
    }

    /// `bumpmap`: one nested texture (any name; the height field) and one nested BSDF,
    /// `scale` (default 1).
    pub(super) fn bumpmap_bsdf(&mut self, p: &Props) -> crate::Result<Bsdf> {
        let g = self.g;
        let mut height = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            if g.objs[c].class != Class::Texture {
                continue;
            }
            p.consume(prop);
            if height.is_some() {
                return Err(p.err_at(prop, "only a single texture child object can be specified"));
            }
            height = Some(self.texture(c)?);
        }
        let nested = self.single_nested_bsdf(p)?;
        let Some(height) = height else {
            return Err(p.err("exactly one texture child object must be specified"));
        };
        let scale = p.float_or("scale", 1.0)? as f32;
        Ok(Bsdf::BumpMap {
            height,
            scale,
            nested: Box::new(nested),
        })
    }

    /// `normalmap`: the texture `normalmap` (required) and one nested BSDF.
    pub(super) fn normalmap_bsdf(&mut self, p: &Props) -> crate::Result<Bsdf> {
        if !p.has("normalmap") {
            return Err(p.err("the parameter \"normalmap\" (a texture) is required"));
        }
        let normals = self.texture_param(p, "normalmap", 0.0)?;
        let nested = self.single_nested_bsdf(p)?;
        Ok(Bsdf::NormalMap {
            normals,
            nested: Box::new(nested),
        })
    }
}
