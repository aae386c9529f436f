//! OpenEXR output (f32, ZIP, provenance as header attributes) and input.

use crate::{Error, Result};
use exr::prelude::*;
use std::path::Path;

/// An RGB image read from or written to disk.
#[derive(Clone, Debug)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first.
    pub pixels: Vec<[f32; 3]>,
    /// String attributes from the header (`ptlab.*` provenance and any other text).
    pub attributes: Vec<(String, String)>,
}

/// The layer header of a ptlab EXR: software name, and every `(key, value)` as a text
/// attribute (non-ASCII characters of values become `?`; a non-ASCII key is an error).
fn layer_attributes(attributes: &[(String, String)]) -> Result<LayerAttributes> {
    let mut attrs = LayerAttributes::named("");
    attrs.software_name = Some(Text::from("ptlab"));
    for (k, v) in attributes {
        let key = Text::new_or_none(k)
            .ok_or_else(|| Error::Invalid(format!("EXR attribute name `{k}` is not ASCII")))?;
        let value = Text::new_or_none(v.replace(|c: char| !c.is_ascii(), "?"))
            .unwrap_or_else(|| Text::from("?"));
        attrs.other.insert(key, AttributeValue::Text(value));
    }
    Ok(attrs)
}

/// A missing file is an I/O "not found" error naming it, before the EXR reader's own
/// less specific message.
fn must_exist(path: &Path) -> Result<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(Error::io(
            path,
            std::io::Error::from(std::io::ErrorKind::NotFound),
        ))
    }
}

/// Writes f32 RGB with ZIP compression, atomically (temporary file, then rename); every
/// `(key, value)` becomes a text attribute of the layer header.
pub fn write_rgb(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[[f32; 3]],
    attributes: &[(String, String)],
) -> Result<()> {
    if pixels.len() != width as usize * height as usize {
        return Err(Error::Invalid(format!(
            "{}: {} pixels for a {width}×{height} image",
            path.display(),
            pixels.len()
        )));
    }
    let w = width as usize;
    let attrs = layer_attributes(attributes)?;
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let p = pixels[pos.y() * w + pos.x()];
        (p[0], p[1], p[2])
    });
    let layer = Layer::new(
        (width as usize, height as usize),
        attrs,
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let image = Image::from_layer(layer);
    crate::film::write_atomic(path, |tmp| {
        image
            .write()
            .to_file(tmp)
            .map_err(|e| Error::format(path, format!("cannot write EXR: {e}")))
    })
}

/// Reads the first RGB(A) layer (alpha ignored) as f32, with its text attributes.
pub fn read_rgb(path: &Path) -> Result<RgbImage> {
    must_exist(path)?;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<[f32; 3]>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .map_err(|e| Error::format(path, format!("not a readable RGB EXR image: {e}")))?;
    let layer = &image.layer_data;
    let mut attributes = Vec::new();
    for (k, v) in &layer.attributes.other {
        if let AttributeValue::Text(t) = v {
            attributes.push((k.to_string(), t.to_string()));
        }
    }
    attributes.sort();
    Ok(RgbImage {
        width: layer.size.width() as u32,
        height: layer.size.height() as u32,
        pixels: layer.channel_data.pixels.1.clone(),
        attributes,
    })
}

/// Named f32 channels read from or written to disk (the `aov` integrator's film).
#[derive(Clone, Debug)]
pub struct ChannelImage {
    pub width: u32,
    pub height: u32,
    /// (channel name, row-major values), in the order given to [`write_channels`] or, read
    /// back, in the file's order (EXR sorts its channel list by name).
    pub channels: Vec<(String, Vec<f32>)>,
    pub attributes: Vec<(String, String)>,
}

impl ChannelImage {
    /// The values of channel `name`, if the image has it.
    pub fn channel(&self, name: &str) -> Option<&[f32]> {
        self.channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// Writes named f32 channels (one layer, ZIP, atomically) with `(key, value)` text
/// attributes, as [`write_rgb`] does for RGB. Mitsuba's multichannel EXRs have the same
/// shape: `R, G, B` beside `name.X`-style channels, which RGB readers ([`read_rgb`]) take
/// the `R, G, B` of.
pub fn write_channels(
    path: &Path,
    width: u32,
    height: u32,
    channels: &[(String, Vec<f32>)],
    attributes: &[(String, String)],
) -> Result<()> {
    let n = width as usize * height as usize;
    let mut list = SmallVec::<[AnyChannel<FlatSamples>; 4]>::new();
    for (name, values) in channels {
        if values.len() != n {
            return Err(Error::Invalid(format!(
                "{}: channel {name} has {} values for a {width}×{height} image",
                path.display(),
                values.len()
            )));
        }
        let text = Text::new_or_none(name)
            .ok_or_else(|| Error::Invalid(format!("EXR channel name `{name}` is not ASCII")))?;
        list.push(AnyChannel::new(text, FlatSamples::F32(values.clone())));
    }
    let attrs = layer_attributes(attributes)?;
    let layer = Layer::new(
        (width as usize, height as usize),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let image = Image::from_layer(layer);
    crate::film::write_atomic(path, |tmp| {
        image
            .write()
            .to_file(tmp)
            .map_err(|e| Error::format(path, format!("cannot write EXR: {e}")))
    })
}

/// Reads every channel of the first layer as f32, with its text attributes.
pub fn read_channels(path: &Path) -> Result<ChannelImage> {
    must_exist(path)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| Error::format(path, format!("not a readable EXR image: {e}")))?;
    let layer = &image.layer_data;
    let channels = layer
        .channel_data
        .list
        .iter()
        .map(|c| {
            let v: Vec<f32> = c.sample_data.values_as_f32().collect();
            (c.name.to_string(), v)
        })
        .collect();
    let mut attributes = Vec::new();
    for (k, v) in &layer.attributes.other {
        if let AttributeValue::Text(t) = v {
            attributes.push((k.to_string(), t.to_string()));
        }
    }
    attributes.sort();
    Ok(ChannelImage {
        width: layer.size.width() as u32,
        height: layer.size.height() as u32,
        channels,
        attributes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_with_attributes() {
        let dir = std::env::temp_dir().join(format!("ptlab-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.exr");
        let px: Vec<[f32; 3]> = (0..12).map(|i| [i as f32, 0.5, -1.0]).collect();
        let attrs = vec![("ptlab.spp".to_string(), "64".to_string())];
        write_rgb(&path, 4, 3, &px, &attrs).unwrap();
        let img = read_rgb(&path).unwrap();
        assert_eq!((img.width, img.height), (4, 3));
        assert_eq!(img.pixels, px);
        assert!(img.attributes.contains(&attrs[0]));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Named channels survive a round trip, and an RGB reader takes the R, G, B of a
    /// multichannel file.
    #[test]
    fn channels_round_trip_and_rgb_readers_see_the_leading_rgb() {
        let dir = std::env::temp_dir().join(format!("ptlab-exr-ch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.exr");
        let ch = |name: &str, k: f32| (name.to_string(), (0..6).map(|i| i as f32 * k).collect());
        let channels = vec![
            ch("R", 1.0),
            ch("G", 2.0),
            ch("B", 3.0),
            ch("image.A", 0.5),
            ch("depth.y.T", -1.0),
        ];
        write_channels(&path, 3, 2, &channels, &[]).unwrap();
        let back = read_channels(&path).unwrap();
        assert_eq!((back.width, back.height), (3, 2));
        for (name, values) in &channels {
            assert_eq!(back.channel(name).unwrap(), values.as_slice(), "{name}");
        }
        let rgb = read_rgb(&path).unwrap();
        assert_eq!(rgb.pixels[5], [5.0, 10.0, 15.0]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
