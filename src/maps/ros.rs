//! ROS `map_server` occupancy maps, the format of ROS 1's map_server and
//! of ROS 2's nav2: a YAML file naming an 8-bit PGM or PNG image. They are
//! read as nav2 reads them (`loadMapYaml` and `loadMapFromFile` in
//! nav2_map_server/src/map_io.cpp of ros-navigation/navigation2), into an
//! [`OccupancyGrid`] at the image's own resolution, and written the way
//! its map saver writes a trinary map.
//!
//! # The YAML file
//!
//! | key | meaning |
//! |---|---|
//! | `image` | the image file, relative to the YAML file's folder (or absolute) |
//! | `resolution` | side of a pixel, m |
//! | `origin` | `[x, y, yaw]`: world position (m) of the lower-left corner of the lower-left pixel, and the map's rotation (rad), which must be 0 |
//! | `negate` | 0 or 1 (also `false` / `true`): 1 reads dark pixels as free |
//! | `occupied_thresh`, `free_thresh` | occupancy thresholds in [0, 1], free below occupied |
//! | `mode` | optional: `trinary` (the default), `scale` or `raw` |
//!
//! Other keys are ignored, as nav2 ignores them (tools add their own).
//!
//! # Frames
//!
//! Row 0 of the image is the top of the map (largest y), and `origin` is
//! the lower-left corner of its last row's first pixel. The reader flips
//! the rows, so that image pixel (x, y) is grid cell (x, height − 1 − y)
//! with row 0 at the bottom, as [`OccupancyGrid`] counts; [`write`] flips
//! them back. Past this module no code sees image rows.
//!
//! # Pixels
//!
//! A pixel's shade is the mean of its colour channels over 255 (nav2
//! averages R, G and B; a grey image has one channel), and its occupancy
//! is 1 − shade, or the shade itself with `negate`. Then, by mode:
//!
//! - `trinary`: occupied when the occupancy is above `occupied_thresh`,
//!   free when it is below `free_thresh`, unknown otherwise. Both
//!   comparisons are strict, as nav2's code has them (the comment in its
//!   header says ≥ and ≤): a pixel exactly at a threshold is unknown.
//! - `scale`: nav2 maps the occupancies between the thresholds linearly
//!   onto 1–99 %. Our grid has no such values, so they are unknown, and
//!   `scale` reads like `trinary`.
//! - `raw`: nav2 takes the pixel value (the rounded mean, 0–255) as the
//!   occupancy in percent, unknown above 100, and ignores `negate` and the
//!   thresholds. We ignore `negate` too, and, to make the percentage
//!   binary, apply the thresholds to value / 100 with the comparisons of
//!   `trinary`: 0 is free and 100 occupied with any usable thresholds.
//!
//! A pixel whose alpha is below 255 is unknown in every mode. nav2 makes
//! it unknown in `scale` only; in `trinary` it averages the alpha into the
//! shade as a fourth channel, which makes a transparent pixel dark
//! (occupied) and shifts every opaque grey, and in `raw` it ignores it.
//! Unknown is the reading that claims nothing.
//!
//! A PGM whose maximum value is below 255 is scaled to 0–255 (by the
//! `image` crate), as nav2's image library does. A 16-bit image is refused.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use image::codecs::png::PngDecoder;
use image::codecs::pnm::PnmDecoder;
use image::io::Limits;
use image::{ColorType, ImageDecoder, ImageFormat};
use serde::Deserialize;

use super::occupancy::{Occupancy, OccupancyGrid};
use crate::config::{ConfigError, Invalid};
use crate::geometry::Vec2;

/// Most pixels an image may have: 40 million, past a 130 m × 100 m floor
/// at 0.02 m (32.5 million). The decoded image (at most 4 bytes a pixel,
/// 160 MB) and the grid (1 byte a cell) stay well under a gigabyte; a
/// larger map should be cropped or saved coarser.
pub const MAX_MAP_PIXELS: u64 = 40_000_000;

/// Longest side a map may span, m: a campus. A longer one is most likely a
/// mistyped `resolution` (centimetres for metres).
pub const MAX_MAP_EXTENT_M: f64 = 1000.0;

/// Largest pixel value of a `raw` map, an occupancy in percent (nav2's
/// "occupied" cell value); larger values are unknown.
const RAW_MAX_PERCENT: f64 = 100.0;

/// Largest value of an 8-bit channel: white, or an opaque alpha.
const CHANNEL_MAX: u8 = u8::MAX;

/// What [`write`] puts in its PGM (nav2's and ROS 1's trinary saver):
/// black for occupied, near-white for free, the usual grey for unknown.
const WRITTEN_OCCUPIED: u8 = 0;
const WRITTEN_FREE: u8 = 254;
const WRITTEN_UNKNOWN: u8 = 205;
/// The thresholds [`write`] declares: ROS 1's map_saver's, which nav2's
/// saver also writes for trinary maps since 2025. The grey 205 has
/// occupancy 50/255 ≈ 0.19608, just above 0.196, so it reads back as
/// unknown; under nav2's older default of 0.25 it would read as free.
const WRITTEN_OCCUPIED_THRESH: f64 = 0.65;
const WRITTEN_FREE_THRESH: f64 = 0.196;

/// How pixels become occupancy (see the module's documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapMode {
    Trinary,
    Scale,
    Raw,
}

impl MapMode {
    const NAMES: [(&'static str, MapMode); 3] = [
        ("trinary", MapMode::Trinary),
        ("scale", MapMode::Scale),
        ("raw", MapMode::Raw),
    ];

    /// The mode of a YAML `mode` value (lower case, as nav2 spells them).
    fn from_name(name: &str) -> Option<MapMode> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, mode)| *mode)
    }
}

/// A map read from a ROS map YAML file.
#[derive(Debug, Clone, PartialEq)]
pub struct RosMap {
    /// The map at the image's resolution, row 0 at the bottom.
    pub grid: OccupancyGrid,
    /// The image file, as the YAML names it joined to the YAML's folder.
    pub image: PathBuf,
    pub mode: MapMode,
    /// Dark pixels are free (`negate: 1`); ignored by [`MapMode::Raw`].
    pub negate: bool,
    /// Occupancies above this are occupied, in [0, 1].
    pub occupied_thresh: f64,
    /// Occupancies below this are free, in [0, 1].
    pub free_thresh: f64,
}

/// Reads a map YAML file and its image, naming the file and the key in
/// every error.
pub fn read(yaml_path: &Path) -> Result<RosMap, ConfigError> {
    let text = crate::config::read_text(yaml_path)?;
    parse(&text, yaml_path, |image| {
        std::fs::read(image).map_err(|error| {
            Invalid::new(
                "image",
                format!(
                    "cannot read {}: {error} (a relative `image` is taken from the YAML file's folder)",
                    image.display()
                ),
            )
            .in_file(yaml_path)
        })
    })
}

/// Parses a map YAML text and decodes its image, with no file access of
/// its own: `yaml_path` names the file in errors and anchors the relative
/// image path, and `load_image` is given that path and returns the image
/// file's bytes. Any input gives a map or an error, never a panic.
pub fn parse(
    yaml_text: &str,
    yaml_path: &Path,
    load_image: impl FnOnce(&Path) -> Result<Vec<u8>, ConfigError>,
) -> Result<RosMap, ConfigError> {
    let fields: Fields = serde_saphyr::from_str(yaml_text).map_err(|e| {
        // The first line has the position and the reason; the rest quotes
        // the text around it, under a name that is not the file's.
        let error = e.to_string();
        let first = error.lines().next().unwrap_or_default();
        ConfigError::Parse {
            path: yaml_path.to_path_buf(),
            message: format!(
                "{}; a ROS map YAML is a mapping with the keys image, resolution, origin, \
                 negate, occupied_thresh, free_thresh and optionally mode",
                first.trim_start_matches("error: ")
            ),
        }
    })?;
    let header = fields.validate().map_err(|e| e.in_file(yaml_path))?;
    let image = yaml_path
        .parent()
        .unwrap_or(Path::new(""))
        .join(&header.image);
    let bytes = load_image(&image)?;
    let pixels = decode(&bytes, &image, header.resolution_m).map_err(|e| e.in_file(yaml_path))?;
    Ok(RosMap {
        grid: pixels.to_grid(&header),
        image,
        mode: header.mode,
        negate: header.negate,
        occupied_thresh: header.occupied_thresh,
        free_thresh: header.free_thresh,
    })
}

/// Writes `grid` as a trinary ROS map: `<stem>.pgm` (binary PGM, row 0 at
/// the top; 0 occupied, 254 free, 205 unknown) beside `yaml_path`, and the
/// YAML naming it, with `origin: [x, y, 0]`, `negate: 0`,
/// `occupied_thresh: 0.65` and `free_thresh: 0.196`. [`read`] gives the
/// same grid back. Refuses a grid [`read`] would refuse (empty, too large,
/// a resolution or origin that is not a finite positive / finite number).
pub fn write(yaml_path: &Path, grid: &OccupancyGrid) -> anyhow::Result<()> {
    let cannot = || format!("cannot write the ROS map {}", yaml_path.display());
    if !(grid.resolution_m.is_finite() && grid.resolution_m > 0.0) {
        bail!(
            "{}: the grid's resolution must be a positive number of m, got {}",
            cannot(),
            grid.resolution_m
        );
    }
    if !(grid.origin.x.is_finite() && grid.origin.y.is_finite()) {
        bail!(
            "{}: the grid's origin is not finite: {:?}",
            cannot(),
            grid.origin
        );
    }
    check_size(grid.width as u64, grid.height as u64, grid.resolution_m)
        .map_err(|e| anyhow::anyhow!("{}: {}", cannot(), e.reason))?;
    let Some(stem) = yaml_path.file_stem().and_then(|s| s.to_str()) else {
        bail!(
            "{}: the path has no UTF-8 file name to name the image by",
            cannot()
        );
    };
    let image_name = format!("{stem}.pgm");
    let image_path = yaml_path.with_file_name(&image_name);
    if image_path == yaml_path {
        bail!(
            "{}: the YAML path must not end in .pgm, the image's name",
            cannot()
        );
    }

    let header = format!("P5\n{} {}\n{}\n", grid.width, grid.height, CHANNEL_MAX);
    let mut pgm = Vec::with_capacity(header.len() + grid.width * grid.height);
    pgm.extend_from_slice(header.as_bytes());
    // The top row first.
    for row in grid.cells().chunks(grid.width).rev() {
        pgm.extend(row.iter().map(|cell| match cell {
            Occupancy::Occupied => WRITTEN_OCCUPIED,
            Occupancy::Free => WRITTEN_FREE,
            Occupancy::Unknown => WRITTEN_UNKNOWN,
        }));
    }
    std::fs::write(&image_path, pgm)
        .with_context(|| format!("cannot write {}", image_path.display()))?;

    // Floats in Rust's shortest round-trip form, and the image name as a
    // JSON string, which YAML reads as a double-quoted scalar whatever the
    // name holds.
    let yaml = format!(
        "image: {}\nmode: trinary\nresolution: {:?}\norigin: [{:?}, {:?}, 0.0]\nnegate: 0\n\
         occupied_thresh: {WRITTEN_OCCUPIED_THRESH:?}\nfree_thresh: {WRITTEN_FREE_THRESH:?}\n",
        serde_json::to_string(&image_name)?,
        grid.resolution_m,
        grid.origin.x,
        grid.origin.y,
    );
    std::fs::write(yaml_path, yaml).with_context(|| format!("cannot write {}", yaml_path.display()))
}

/// The YAML as written: every key optional here, so that a missing one is
/// refused by name in [`Fields::validate`]. Unknown keys are ignored.
#[derive(Debug, Deserialize)]
struct Fields {
    image: Option<String>,
    resolution: Option<f64>,
    origin: Option<Vec<f64>>,
    negate: Option<Negate>,
    occupied_thresh: Option<f64>,
    free_thresh: Option<f64>,
    mode: Option<String>,
}

/// `negate` as nav2 reads it: an integer, else a boolean.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Negate {
    Integer(i64),
    Boolean(bool),
}

/// The checked YAML values.
#[derive(Debug)]
struct Header {
    image: String,
    resolution_m: f64,
    origin: Vec2,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: MapMode,
}

/// `[x, y, yaw]`.
const ORIGIN_LEN: usize = 3;

fn required<T>(value: Option<T>, key: &str) -> Result<T, Invalid> {
    value.ok_or_else(|| Invalid::new(key, "missing; a ROS map YAML needs it (docs/maps.md)"))
}

fn threshold(value: Option<f64>, key: &str) -> Result<f64, Invalid> {
    let t = required(value, key)?;
    if !(0.0..=1.0).contains(&t) {
        return Err(Invalid::new(
            key,
            format!("must be an occupancy between 0 and 1, got {t}"),
        ));
    }
    Ok(t)
}

impl Fields {
    fn validate(self) -> Result<Header, Invalid> {
        let image = required(self.image, "image")?;
        if image.is_empty() {
            return Err(Invalid::new("image", "is empty: name the map's image file"));
        }
        let resolution_m = required(self.resolution, "resolution")?;
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return Err(Invalid::new(
                "resolution",
                format!("must be a positive number of m per pixel, got {resolution_m}"),
            ));
        }
        let origin = required(self.origin, "origin")?;
        let [x, y, yaw] = <[f64; ORIGIN_LEN]>::try_from(origin.as_slice()).map_err(|_| {
            Invalid::new(
                "origin",
                format!("must be [x, y, yaw], got {} numbers", origin.len()),
            )
        })?;
        if !(x.is_finite() && y.is_finite() && yaw.is_finite()) {
            return Err(Invalid::new(
                "origin",
                format!("must be finite numbers, got {origin:?}"),
            ));
        }
        if yaw != 0.0 {
            return Err(Invalid::new(
                "origin",
                format!(
                    "yaw {yaw} rad: a rotated map is not supported; rotate the image and set the yaw to 0"
                ),
            ));
        }
        let negate = match required(self.negate, "negate")? {
            Negate::Integer(0) | Negate::Boolean(false) => false,
            Negate::Integer(1) | Negate::Boolean(true) => true,
            Negate::Integer(other) => {
                return Err(Invalid::new(
                    "negate",
                    format!("must be 0 or 1 (or false / true), got {other}"),
                ))
            }
        };
        let occupied_thresh = threshold(self.occupied_thresh, "occupied_thresh")?;
        let free_thresh = threshold(self.free_thresh, "free_thresh")?;
        if free_thresh >= occupied_thresh {
            return Err(Invalid::new(
                "free_thresh",
                format!(
                    "{free_thresh} must be below occupied_thresh ({occupied_thresh}): \
                     no pixel can be both free and occupied"
                ),
            ));
        }
        let mode = match self.mode {
            None => MapMode::Trinary,
            Some(name) => MapMode::from_name(&name).ok_or_else(|| {
                Invalid::new(
                    "mode",
                    format!("unknown mode {name:?}: use trinary, scale or raw"),
                )
            })?,
        };
        Ok(Header {
            image,
            resolution_m,
            origin: Vec2::new(x, y),
            negate,
            occupied_thresh,
            free_thresh,
            mode,
        })
    }
}

/// Refuses an empty map and one past [`MAX_MAP_PIXELS`] or
/// [`MAX_MAP_EXTENT_M`], by the key to change.
fn check_size(width: u64, height: u64, resolution_m: f64) -> Result<(), Invalid> {
    if width == 0 || height == 0 {
        return Err(Invalid::new(
            "image",
            format!("the map is empty ({width} × {height} pixels)"),
        ));
    }
    let pixels = width.saturating_mul(height);
    if pixels > MAX_MAP_PIXELS {
        return Err(Invalid::new(
            "image",
            format!(
                "{width} × {height} = {pixels} pixels is more than the {MAX_MAP_PIXELS} supported \
                 (MAX_MAP_PIXELS): crop the map or save it at a coarser resolution"
            ),
        ));
    }
    let (x_m, y_m) = (width as f64 * resolution_m, height as f64 * resolution_m);
    if x_m.max(y_m) > MAX_MAP_EXTENT_M {
        return Err(Invalid::new(
            "resolution",
            format!(
                "{width} × {height} pixels of {resolution_m} m span {x_m} m × {y_m} m, more than \
                 the {MAX_MAP_EXTENT_M} m a side supported (MAX_MAP_EXTENT_M): check the \
                 resolution (m per pixel)"
            ),
        ));
    }
    Ok(())
}

/// The channels of a decoded pixel.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// 1 (grey) or 3 (RGB).
    colour: usize,
    /// An alpha channel follows the colour.
    alpha: bool,
}

impl Layout {
    fn of(colour: ColorType) -> Result<Layout, String> {
        let (colour, alpha) = match colour {
            ColorType::L8 => (1, false),
            ColorType::La8 => (1, true),
            ColorType::Rgb8 => (3, false),
            ColorType::Rgba8 => (3, true),
            ColorType::L16 | ColorType::La16 | ColorType::Rgb16 | ColorType::Rgba16 => {
                return Err("16-bit images are not supported; save the map as 8-bit".to_string())
            }
            other => {
                return Err(format!(
                "{other:?} pixels are not supported; save the map as an 8-bit grey or colour image"
            ))
            }
        };
        Ok(Layout { colour, alpha })
    }

    fn channels(self) -> usize {
        self.colour + usize::from(self.alpha)
    }
}

/// A decoded image: 8-bit channels, rows from the top.
struct Pixels {
    width: usize,
    height: usize,
    layout: Layout,
    bytes: Vec<u8>,
}

/// Decodes a PGM (any PNM) or PNG image, refusing an empty one, one past
/// the size limits and a 16-bit one before decoding any pixel. Errors name
/// `image` (the path, for the message) under the key to change.
fn decode(bytes: &[u8], image: &Path, resolution_m: f64) -> Result<Pixels, Invalid> {
    let name = image.display();
    let corrupt = |e: image::ImageError| {
        Invalid::new("image", format!("{name}: cannot decode the image: {e}"))
    };
    match image::guess_format(bytes) {
        Ok(ImageFormat::Png) => {
            // Default limits: they cap what the PNG's side chunks may allocate.
            let decoder =
                PngDecoder::with_limits(Cursor::new(bytes), Limits::default()).map_err(corrupt)?;
            pixels_of(decoder, image, resolution_m)
        }
        Ok(ImageFormat::Pnm) => pixels_of(
            PnmDecoder::new(Cursor::new(bytes)).map_err(corrupt)?,
            image,
            resolution_m,
        ),
        _ => Err(Invalid::new(
            "image",
            format!("{name}: not a PGM or PNG image; save the map as an 8-bit PGM or PNG"),
        )),
    }
}

fn pixels_of<'a>(
    decoder: impl ImageDecoder<'a>,
    image: &Path,
    resolution_m: f64,
) -> Result<Pixels, Invalid> {
    let in_image = |key: &str, reason: &dyn std::fmt::Display| {
        Invalid::new(key, format!("{}: {reason}", image.display()))
    };
    let (width, height) = decoder.dimensions();
    check_size(u64::from(width), u64::from(height), resolution_m)
        .map_err(|e| in_image(&e.key, &e.reason))?;
    let layout = Layout::of(decoder.color_type()).map_err(|e| in_image("image", &e))?;
    // Within MAX_MAP_PIXELS × 4 bytes, by the checks above.
    let length = usize::try_from(decoder.total_bytes())
        .map_err(|_| in_image("image", &"the image is too large for this machine"))?;
    let mut bytes = vec![0; length];
    decoder
        .read_image(&mut bytes)
        .map_err(|e| in_image("image", &format!("cannot decode the image: {e}")))?;
    Ok(Pixels {
        width: width as usize,
        height: height as usize,
        layout,
        bytes,
    })
}

impl Pixels {
    /// The grid, rows flipped (image row 0 is the top).
    fn to_grid(&self, header: &Header) -> OccupancyGrid {
        let mut grid = OccupancyGrid::filled(
            header.origin,
            header.resolution_m,
            self.width,
            self.height,
            Occupancy::Unknown,
        );
        let row_bytes = self.width * self.layout.channels();
        for (y, row) in self.bytes.chunks_exact(row_bytes).enumerate() {
            let j = self.height - 1 - y;
            for (i, pixel) in row.chunks_exact(self.layout.channels()).enumerate() {
                let (colour, alpha) = pixel.split_at(self.layout.colour);
                let opaque = alpha.first().is_none_or(|&a| a == CHANNEL_MAX);
                if opaque {
                    grid.set(i, j, header.classify(colour));
                }
            }
        }
        grid
    }
}

impl Header {
    /// The occupancy of an opaque pixel's colour channels.
    fn classify(&self, colour: &[u8]) -> Occupancy {
        let sum: u32 = colour.iter().map(|&c| u32::from(c)).sum();
        let mean = f64::from(sum) / colour.len() as f64;
        let occupancy = match self.mode {
            MapMode::Trinary | MapMode::Scale => {
                let shade = mean / f64::from(CHANNEL_MAX);
                if self.negate {
                    shade
                } else {
                    1.0 - shade
                }
            }
            MapMode::Raw => {
                let percent = mean.round();
                if percent > RAW_MAX_PERCENT {
                    return Occupancy::Unknown;
                }
                percent / RAW_MAX_PERCENT
            }
        };
        if occupancy > self.occupied_thresh {
            Occupancy::Occupied
        } else if occupancy < self.free_thresh {
            Occupancy::Free
        } else {
            Occupancy::Unknown
        }
    }
}

#[cfg(test)]
mod tests;
