//! Parameters of the BSDF plugins added for Mitsuba conformance (issue 16), kept beside
//! `plugins.rs` so that each plugin reads its own parameters: the adapters `bumpmap`
//! (`bumpmap.cpp`), `normalmap` (`normalmap.cpp`) and `blendbsdf` (`blendbsdf.cpp`),
//! `pplastic` (`pplastic.cpp`), and `alpha`/`alpha_u`/`alpha_v` as textures for
//! `roughconductor`, `roughdielectric` and `pplastic` (Mitsuba 3.9.1 reads them with
//! `props.texture<Texture>`; `roughplastic` reads a plain float, so it stays a float).

use super::Builder;
use crate::bsdf::pplastic::PPlastic;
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
        self.one_nested_bsdf(
            p,
            "only a single BSDF child object can be specified",
            "exactly one BSDF child object must be specified",
        )
    }

    /// The one nested BSDF of an adapter, with the plugin's own Mitsuba messages for a
    /// second child (`too_many`, at its line) and for none (`missing`).
    pub(in crate::scene) fn one_nested_bsdf(
        &mut self,
        p: &Props,
        too_many: &str,
        missing: &str,
    ) -> crate::Result<Bsdf> {
        let g = self.g;
        let mut nested = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            if g.objs[c].class != Class::Bsdf {
                continue;
            }
            p.consume(prop);
            if nested.is_some() {
                return Err(p.err_at(prop, too_many));
            }
            nested = Some(self.bsdf(c)?);
        }
        nested.ok_or_else(|| p.err(missing))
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

    /// `blendbsdf`: `weight` (float or texture, required — Mitsuba 3.9.1 has no default)
    /// and exactly two nested BSDFs, in document order.
    pub(super) fn blend_bsdf(&mut self, p: &Props) -> crate::Result<Bsdf> {
        let g = self.g;
        if !p.has("weight") {
            return Err(
                p.err("the parameter \"weight\" (a float or texture in [0, 1]) is required")
            );
        }
        let weight = self.texture_param(p, "weight", 0.5)?;
        let mut nested = Vec::new();
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            if g.objs[c].class != Class::Bsdf {
                continue;
            }
            p.consume(prop);
            if nested.len() == 2 {
                return Err(p.err_at(prop, "a blendbsdf takes exactly two child BSDFs"));
            }
            nested.push(self.bsdf(c)?);
        }
        let Ok(bsdfs) = <[Bsdf; 2]>::try_from(nested) else {
            return Err(p.err("two child BSDFs must be specified"));
        };
        Ok(Bsdf::Blend {
            weight,
            bsdfs: Box::new(bsdfs),
        })
    }

    /// `pplastic`: `diffuse_reflectance` 0.5, `specular_reflectance` unset (= 1),
    /// `int_ior` "polypropylene", `ext_ior` "air" (positive and different), the microfacet
    /// parameters of `roughconductor` (beckmann, `alpha` 0.1, textures allowed,
    /// `sample_visible` true).
    pub(super) fn pplastic_bsdf(&mut self, p: &Props) -> crate::Result<Bsdf> {
        let int_ior = Self::ior_param(p, "int_ior", "polypropylene")?;
        let ext_ior = Self::ior_param(p, "ext_ior", "air")?;
        if int_ior < 0.0 || ext_ior < 0.0 || int_ior == ext_ior {
            return Err(p.err(
                "the interior and exterior indices of refraction must be positive and differ",
            ));
        }
        let diffuse = self.texture_param(p, "diffuse_reflectance", 0.5)?;
        let specular = if p.has("specular_reflectance") {
            Some(self.texture_param(p, "specular_reflectance", 1.0)?)
        } else {
            None
        };
        let (distribution, alpha_u, alpha_v) = self.microfacet_textures(p)?;
        let sample_visible = p.bool_or("sample_visible", true)?;
        Ok(Bsdf::PPlastic(Box::new(PPlastic::new(
            distribution,
            alpha_u,
            alpha_v,
            sample_visible,
            int_ior / ext_ior,
            diffuse,
            specular,
        ))))
    }
}
