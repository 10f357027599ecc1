//! The ROS map reader and writer on small synthetic maps, and on the nav2
//! maps shipped in scenarios/maps/ros/.

use std::path::{Path, PathBuf};

use image::codecs::png::PngEncoder;
use image::{ColorType, ImageEncoder};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

use Occupancy::{Free, Occupied, Unknown};

/// Where the synthetic maps claim to be (they are never read from disk).
const YAML_PATH: &str = "/maps/test.yaml";

/// A valid YAML, each line `key: value`, before `with`'s changes.
const BASE: [(&str, &str); 6] = [
    ("image", "map.pgm"),
    ("resolution", "0.1"),
    ("origin", "[1.5, -2.0, 0.0]"),
    ("negate", "0"),
    ("occupied_thresh", "0.65"),
    ("free_thresh", "0.25"),
];

/// The base YAML with `changes` applied: a value replaces the base's (or
/// is added), `None` removes the key.
fn yaml_with(changes: &[(&str, Option<&str>)]) -> String {
    let mut lines: Vec<(String, String)> = BASE
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    for (key, value) in changes {
        lines.retain(|(k, _)| k != key);
        if let Some(value) = value {
            lines.push((key.to_string(), value.to_string()));
        }
    }
    lines.iter().map(|(k, v)| format!("{k}: {v}\n")).collect()
}

/// A binary PGM (16-bit samples, big-endian, when `maxval` > 255).
fn pgm(width: usize, height: usize, maxval: u16, samples: &[u16]) -> Vec<u8> {
    let mut out = format!("P5\n{width} {height}\n{maxval}\n").into_bytes();
    for &s in samples {
        if maxval > 255 {
            out.extend_from_slice(&s.to_be_bytes());
        } else {
            out.push(s as u8);
        }
    }
    out
}

/// A grey PGM of 8-bit pixels, rows from the top.
fn grey(width: usize, pixels: &[u8]) -> Vec<u8> {
    let samples: Vec<u16> = pixels.iter().map(|&p| u16::from(p)).collect();
    pgm(width, pixels.len() / width, 255, &samples)
}

fn png(width: u32, height: u32, colour: ColorType, bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    PngEncoder::new(&mut out)
        .write_image(bytes, width, height, colour)
        .unwrap();
    out
}

fn parse_with(yaml: &str, image: Vec<u8>) -> Result<RosMap, ConfigError> {
    parse(yaml, Path::new(YAML_PATH), |_| Ok(image))
}

/// The cells of a one-row map, left to right.
fn row(map: &RosMap) -> Vec<Occupancy> {
    assert_eq!(map.grid.height, 1);
    map.grid.cells().to_vec()
}

/// Asserts a refusal in the YAML file naming `key`, with `reason_part` in
/// its reason; returns the message.
#[track_caller]
fn assert_refused(result: Result<RosMap, ConfigError>, key: &str, reason_part: &str) -> String {
    let error = result.expect_err("the map was accepted");
    let message = error.to_string();
    match &error {
        ConfigError::Invalid {
            path,
            key: k,
            reason,
        } => {
            assert_eq!(path, Path::new(YAML_PATH), "{message}");
            assert_eq!(k, key, "{message}");
            assert!(reason.contains(reason_part), "{message}");
        }
        other => panic!("not a refusal by key: {other}"),
    }
    message
}

fn tiny_image() -> Vec<u8> {
    grey(2, &[0, 254, 205, 254])
}

#[test]
fn each_missing_key_is_refused_by_name() {
    for (key, _) in BASE {
        let yaml = yaml_with(&[(key, None)]);
        assert_refused(parse_with(&yaml, tiny_image()), key, "missing");
    }
    // `mode` is optional: trinary.
    let map = parse_with(&yaml_with(&[]), tiny_image()).unwrap();
    assert_eq!(map.mode, MapMode::Trinary);
}

#[test]
fn an_unknown_mode_is_refused() {
    for mode in ["ternary", "Trinary", "\"\""] {
        let yaml = yaml_with(&[("mode", Some(mode))]);
        assert_refused(
            parse_with(&yaml, tiny_image()),
            "mode",
            "use trinary, scale or raw",
        );
    }
}

#[test]
fn a_resolution_that_is_not_positive_and_finite_is_refused() {
    for value in ["0", "-0.05", ".nan", ".inf", "-.inf"] {
        let yaml = yaml_with(&[("resolution", Some(value))]);
        assert_refused(parse_with(&yaml, tiny_image()), "resolution", "positive");
    }
}

#[test]
fn thresholds_outside_0_to_1_or_not_in_order_are_refused() {
    for (key, value) in [
        ("occupied_thresh", "1.5"),
        ("occupied_thresh", ".nan"),
        ("free_thresh", "-0.1"),
        ("free_thresh", ".inf"),
    ] {
        let yaml = yaml_with(&[(key, Some(value))]);
        assert_refused(parse_with(&yaml, tiny_image()), key, "between 0 and 1");
    }
    for free in ["0.65", "0.7"] {
        let yaml = yaml_with(&[("free_thresh", Some(free))]);
        assert_refused(
            parse_with(&yaml, tiny_image()),
            "free_thresh",
            "below occupied_thresh",
        );
    }
}

#[test]
fn negate_is_0_1_or_a_boolean() {
    for value in ["2", "-1"] {
        let yaml = yaml_with(&[("negate", Some(value))]);
        assert_refused(parse_with(&yaml, tiny_image()), "negate", "0 or 1");
    }
    for (value, negate) in [("0", false), ("1", true), ("false", false), ("true", true)] {
        let yaml = yaml_with(&[("negate", Some(value))]);
        assert_eq!(
            parse_with(&yaml, tiny_image()).unwrap().negate,
            negate,
            "{value}"
        );
    }
}

#[test]
fn a_rotated_or_non_finite_origin_is_refused() {
    let yaml = yaml_with(&[("origin", Some("[0.0, 0.0, 0.1]"))]);
    assert_refused(
        parse_with(&yaml, tiny_image()),
        "origin",
        "a rotated map is not supported",
    );
    for origin in ["[.nan, 0.0, 0.0]", "[0.0, .inf, 0.0]", "[0.0, 0.0, .nan]"] {
        let yaml = yaml_with(&[("origin", Some(origin))]);
        assert_refused(parse_with(&yaml, tiny_image()), "origin", "finite");
    }
    for origin in ["[0.0, 0.0]", "[0.0, 0.0, 0.0, 0.0]"] {
        let yaml = yaml_with(&[("origin", Some(origin))]);
        assert_refused(parse_with(&yaml, tiny_image()), "origin", "[x, y, yaw]");
    }
}

#[test]
fn a_missing_image_is_refused_naming_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let yaml_path = dir.path().join("lost.yaml");
    std::fs::write(&yaml_path, yaml_with(&[("image", Some("nowhere.pgm"))])).unwrap();
    let message = read(&yaml_path).unwrap_err().to_string();
    let image = dir.path().join("nowhere.pgm");
    assert!(message.contains(&image.display().to_string()), "{message}");
    assert!(message.contains("key `image`"), "{message}");
    let missing_yaml = read(&dir.path().join("absent.yaml"))
        .unwrap_err()
        .to_string();
    assert!(missing_yaml.contains("absent.yaml"), "{missing_yaml}");
}

#[test]
fn a_corrupt_or_foreign_image_is_refused_naming_its_path() {
    let image = "/maps/map.pgm";
    let truncated_pgm = grey(4, &[0; 16])[..20].to_vec();
    let mut truncated_png = png(4, 4, ColorType::L8, &[0; 16]);
    truncated_png.truncate(truncated_png.len() / 2);
    for (bytes, what) in [
        (truncated_pgm, "cannot decode"),
        (truncated_png, "cannot decode"),
        (b"P5\nfour 4\n255\n".to_vec(), "cannot decode"),
        (b"BM\x00\x00 a bitmap".to_vec(), "not a PGM or PNG"),
        (b"plain text".to_vec(), "not a PGM or PNG"),
        (Vec::new(), "not a PGM or PNG"),
    ] {
        let message = assert_refused(parse_with(&yaml_with(&[]), bytes), "image", what);
        assert!(message.contains(image), "{message}");
    }
}

#[test]
fn a_16_bit_image_is_refused_by_name() {
    const SIXTEEN_BIT: &str = "16-bit images are not supported; save the map as 8-bit";
    let deep_pgm = pgm(2, 2, u16::MAX, &[0, 1000, 40000, 65535]);
    assert_refused(parse_with(&yaml_with(&[]), deep_pgm), "image", SIXTEEN_BIT);
    let deep_png = png(2, 2, ColorType::L16, &[0; 8]);
    let yaml = yaml_with(&[("image", Some("map.png"))]);
    assert_refused(parse_with(&yaml, deep_png), "image", SIXTEEN_BIT);
}

#[test]
fn an_image_past_the_pixel_limit_is_refused_before_decoding() {
    // A header alone: the pixels are never read.
    let side = (MAX_MAP_PIXELS as f64).sqrt() as u64 + 1;
    let header = format!("P5\n{side} {side}\n255\n").into_bytes();
    let yaml = yaml_with(&[("resolution", Some("0.01"))]);
    assert_refused(parse_with(&yaml, header), "image", "MAX_MAP_PIXELS");
}

#[test]
fn a_map_past_the_extent_limit_is_refused() {
    let image = grey(100, &[254; 100]);
    let ok = yaml_with(&[("resolution", Some("10"))]);
    assert_eq!(parse_with(&ok, image.clone()).unwrap().grid.width, 100);
    let yaml = yaml_with(&[("resolution", Some("10.01"))]);
    assert_refused(parse_with(&yaml, image), "resolution", "MAX_MAP_EXTENT_M");
}

#[test]
fn an_empty_image_is_refused() {
    for header in ["P5\n0 3\n255\n", "P5\n3 0\n255\n"] {
        let yaml = yaml_with(&[]);
        assert_refused(
            parse_with(&yaml, header.as_bytes().to_vec()),
            "image",
            "empty",
        );
    }
}

#[test]
fn yaml_that_is_not_a_map_description_names_the_file() {
    for text in [
        "image: [unclosed",
        "- a\n- list\n",
        "",
        "resolution: fast\n",
    ] {
        match parse_with(text, tiny_image()) {
            Err(ConfigError::Parse { path, message }) => {
                assert_eq!(path, Path::new(YAML_PATH), "{message}");
                assert!(message.contains("line 1 column"), "{message}");
            }
            Err(ConfigError::Invalid { path, key, .. }) => {
                // An empty document is a map with every key missing.
                assert_eq!(
                    (path.as_path(), key.as_str()),
                    (Path::new(YAML_PATH), "image")
                );
            }
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn trinary_thresholds_are_strict_like_nav2() {
    // Occupancies: 1.0, 0.65 + ε, ~0.647, ~0.251, ~0.196, 0.
    let pixels = [0, 89, 90, 191, 205, 255];
    let map = parse_with(&yaml_with(&[]), grey(6, &pixels)).unwrap();
    assert_eq!(
        row(&map),
        [Occupied, Occupied, Unknown, Unknown, Free, Free]
    );
    // A pixel exactly at a threshold is neither: occupancy 1 is not above
    // 1, and 0 is not below 0.
    let yaml = yaml_with(&[
        ("occupied_thresh", Some("1.0")),
        ("free_thresh", Some("0.0")),
    ]);
    let map = parse_with(&yaml, grey(3, &[0, 128, 255])).unwrap();
    assert_eq!(row(&map), [Unknown, Unknown, Unknown]);
    // The other thresholds move the bands.
    let yaml = yaml_with(&[
        ("occupied_thresh", Some("0.9")),
        ("free_thresh", Some("0.5")),
    ]);
    let map = parse_with(&yaml, grey(4, &[0, 89, 128, 191])).unwrap();
    assert_eq!(row(&map), [Occupied, Unknown, Free, Free]);
}

#[test]
fn negate_reads_light_pixels_as_occupied() {
    let yaml = yaml_with(&[("negate", Some("1"))]);
    let map = parse_with(&yaml, grey(4, &[0, 60, 128, 255])).unwrap();
    assert_eq!(row(&map), [Free, Free, Unknown, Occupied]);
}

#[test]
fn scale_reads_the_in_between_as_unknown() {
    let pixels = [0, 89, 90, 128, 191, 192, 255];
    let trinary = parse_with(&yaml_with(&[]), grey(7, &pixels)).unwrap();
    let scale = parse_with(&yaml_with(&[("mode", Some("scale"))]), grey(7, &pixels)).unwrap();
    assert_eq!(scale.mode, MapMode::Scale);
    assert_eq!(row(&scale), row(&trinary));
    assert_eq!(
        row(&scale),
        [Occupied, Occupied, Unknown, Unknown, Unknown, Free, Free]
    );
}

#[test]
fn raw_reads_percentages_through_the_thresholds_and_ignores_negate() {
    let pixels = [0, 24, 25, 50, 65, 66, 100, 101, 255];
    let expected = [
        Free, Free, Unknown, Unknown, Unknown, Occupied, Occupied, Unknown, Unknown,
    ];
    for negate in ["0", "1"] {
        let yaml = yaml_with(&[("mode", Some("raw")), ("negate", Some(negate))]);
        let map = parse_with(&yaml, grey(pixels.len(), &pixels)).unwrap();
        assert_eq!(row(&map), expected, "negate {negate}");
    }
}

#[test]
fn colour_is_the_mean_of_the_channels_and_transparency_is_unknown() {
    let yaml = yaml_with(&[("image", Some("map.png"))]);
    // Pure green has mean 85 (occupied) though it is bright to the eye.
    let rgb = [0, 0, 0, 255, 255, 255, 0, 255, 0, 255, 255, 0];
    let map = parse_with(&yaml, png(4, 1, ColorType::Rgb8, &rgb)).unwrap();
    assert_eq!(row(&map), [Occupied, Free, Occupied, Unknown]);
    let rgba = [0, 0, 0, 255, 255, 255, 255, 254, 255, 255, 255, 0];
    let map = parse_with(&yaml, png(3, 1, ColorType::Rgba8, &rgba)).unwrap();
    assert_eq!(row(&map), [Occupied, Unknown, Unknown]);
    for mode in ["trinary", "scale", "raw"] {
        let yaml = yaml_with(&[("image", Some("map.png")), ("mode", Some(mode))]);
        let grey_alpha = [0, 255, 0, 0, 254, 255, 254, 128];
        let map = parse_with(&yaml, png(4, 1, ColorType::La8, &grey_alpha)).unwrap();
        // Raw reads black as 0 % (free) and 254 as no percentage.
        let (black, white) = if mode == "raw" {
            (Free, Unknown)
        } else {
            (Occupied, Free)
        };
        assert_eq!(row(&map), [black, Unknown, white, Unknown], "{mode}");
    }
}

#[test]
fn ascii_pgm_and_a_small_maxval_read_like_binary_pgm() {
    let binary = parse_with(&yaml_with(&[]), grey(3, &[0, 205, 255])).unwrap();
    let ascii = parse_with(
        &yaml_with(&[]),
        b"P2\n# ascii\n3 1\n255\n0 205 255\n".to_vec(),
    )
    .unwrap();
    assert_eq!(ascii, binary);
    // maxval 1: 0 black, 1 white.
    let map = parse_with(&yaml_with(&[]), pgm(2, 1, 1, &[0, 1])).unwrap();
    assert_eq!(row(&map), [Occupied, Free]);
}

#[test]
fn image_row_0_is_the_top_and_the_origin_is_the_lower_left_corner() {
    // 3 × 2 pixels, top row occupied-free-free, bottom row free-free-unknown.
    let pixels = [0, 254, 254, 254, 254, 128];
    let yaml = yaml_with(&[("image", Some("map.png"))]);
    for image in [grey(3, &pixels), png(3, 2, ColorType::L8, &pixels)] {
        let map = parse_with(&yaml, image).unwrap();
        let grid = &map.grid;
        assert_eq!((grid.width, grid.height), (3, 2));
        assert_eq!(grid.get(0, 1), Occupied);
        assert_eq!(grid.get(0, 0), Free);
        assert_eq!(grid.get(2, 0), Unknown);
        assert_eq!(grid.cell_box(0, 0).min, Vec2::new(1.5, -2.0));
        assert!((grid.extent().max - Vec2::new(1.8, -1.8)).norm() < 1e-12);
    }
}

#[test]
fn extra_keys_are_accepted_and_the_image_is_found_beside_the_yaml() {
    let yaml = yaml_with(&[
        ("mode", Some("trinary")),
        ("elevation_image", Some("map_ele.pgm")),
        ("comment", Some("\"made by hand\"")),
    ]);
    let mut asked = PathBuf::new();
    let map = parse(&yaml, Path::new(YAML_PATH), |p| {
        asked = p.to_path_buf();
        Ok(tiny_image())
    })
    .unwrap();
    assert_eq!(asked, Path::new("/maps/map.pgm"));
    assert_eq!(map.image, asked);
    let yaml = yaml_with(&[("image", Some("/elsewhere/map.pgm"))]);
    let map = parse_with(&yaml, tiny_image()).unwrap();
    assert_eq!(map.image, Path::new("/elsewhere/map.pgm"));
    // A YAML path without a folder finds its image in the current one.
    let map = parse(
        &yaml_with(&[]),
        Path::new("test.yaml"),
        |_| Ok(tiny_image()),
    )
    .unwrap();
    assert_eq!(map.image, Path::new("map.pgm"));
}

#[test]
fn write_then_read_gives_the_same_grid() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut grid = OccupancyGrid::filled(Vec2::new(-3.25, 1.0 / 3.0), 0.05, 37, 23, Free);
    for j in 0..grid.height {
        for i in 0..grid.width {
            grid.set(i, j, [Free, Occupied, Unknown][rng.random_range(0..3)]);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let yaml_path = dir.path().join("round trip.yaml");
    write(&yaml_path, &grid).unwrap();
    let map = read(&yaml_path).unwrap();
    assert_eq!(map.grid, grid);
    assert_eq!(map.image, dir.path().join("round trip.pgm"));
    assert_eq!((map.mode, map.negate), (MapMode::Trinary, false));
    let yaml = std::fs::read_to_string(&yaml_path).unwrap();
    assert!(
        yaml.contains("image: \"round trip.pgm\"\nmode: trinary\n"),
        "{yaml}"
    );
    // The PGM's first row is the grid's top row.
    let pgm = std::fs::read(&map.image).unwrap();
    assert!(pgm.starts_with(b"P5\n37 23\n255\n"));
    let first_row = &pgm[pgm.len() - grid.width * grid.height..][..grid.width];
    let top: Vec<u8> = (0..grid.width)
        .map(|i| match grid.get(i, grid.height - 1) {
            Occupied => 0,
            Free => 254,
            Unknown => 205,
        })
        .collect();
    assert_eq!(first_row, top);
}

#[test]
fn write_refuses_a_grid_the_reader_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    let yaml_path = dir.path().join("bad.yaml");
    let empty = OccupancyGrid::filled(Vec2::zeros(), 0.05, 0, 4, Free);
    let message = write(&yaml_path, &empty).unwrap_err().to_string();
    assert!(
        message.contains("bad.yaml") && message.contains("empty"),
        "{message}"
    );
    let nan = OccupancyGrid::filled(Vec2::new(f64::NAN, 0.0), 0.05, 2, 2, Free);
    assert!(write(&yaml_path, &nan).is_err());
    assert!(!yaml_path.exists());
    let fine = OccupancyGrid::filled(Vec2::zeros(), 0.05, 2, 2, Free);
    let message = write(&dir.path().join("map.pgm"), &fine)
        .unwrap_err()
        .to_string();
    assert!(message.contains("must not end in .pgm"), "{message}");
}

/// A shipped nav2 map: file stem, pixels, resolution (m), origin (m), and
/// what its grey 205 reads as.
struct Shipped {
    name: &'static str,
    pixels: (usize, usize),
    resolution_m: f64,
    origin: (f64, f64),
    grey_205: Occupancy,
}

/// depot's `free_thresh` is 0.25, above the grey's occupancy 50/255 ≈
/// 0.196, so nav2 (and this reader) read its grey as free; the other two
/// maps' thresholds (0.1, 0.196) leave it unknown.
const SHIPPED: [Shipped; 3] = [
    Shipped {
        name: "depot",
        pixels: (604, 307),
        resolution_m: 0.05,
        origin: (0.0, 0.0),
        grey_205: Free,
    },
    Shipped {
        name: "warehouse",
        pixels: (1006, 1674),
        resolution_m: 0.03,
        origin: (-15.1, -25.0),
        grey_205: Unknown,
    },
    Shipped {
        name: "tb3_sandbox",
        pixels: (384, 384),
        resolution_m: 0.05,
        origin: (-10.0, -10.0),
        grey_205: Unknown,
    },
];

fn shipped_yaml(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/maps/ros")
        .join(format!("{name}.yaml"))
}

/// Share of free, occupied and unknown cells.
fn shares(grid: &OccupancyGrid) -> [f64; 3] {
    let n = grid.cells().len() as f64;
    [Free, Occupied, Unknown].map(|s| grid.cells().iter().filter(|&&c| c == s).count() as f64 / n)
}

#[test]
fn the_shipped_nav2_maps_have_their_sizes_extents_and_plausible_shares() {
    // Loose bounds on free, occupied and unknown: open floor with thin
    // walls; the sandbox is a small arena inside a wide unmapped square.
    let bounds: [[(f64, f64); 3]; 3] = [
        [(0.90, 0.99), (0.01, 0.08), (0.0, 0.0)],
        [(0.75, 0.92), (0.005, 0.05), (0.05, 0.25)],
        [(0.02, 0.10), (0.001, 0.02), (0.88, 0.97)],
    ];
    for (map, bound) in SHIPPED.iter().zip(bounds) {
        let read = read(&shipped_yaml(map.name)).unwrap_or_else(|e| panic!("{e}"));
        let grid = &read.grid;
        assert_eq!((grid.width, grid.height), map.pixels, "{}", map.name);
        assert_eq!(grid.resolution_m, map.resolution_m);
        let extent = grid.extent();
        let (w_m, h_m) = (
            map.pixels.0 as f64 * map.resolution_m,
            map.pixels.1 as f64 * map.resolution_m,
        );
        assert_eq!(extent.min, Vec2::new(map.origin.0, map.origin.1));
        assert!((extent.max - Vec2::new(map.origin.0 + w_m, map.origin.1 + h_m)).norm() < 1e-9);
        let got = shares(grid);
        println!(
            "{}: {w_m:.2} m × {h_m:.2} m, free {:.3}, occupied {:.4}, unknown {:.3}",
            map.name, got[0], got[1], got[2]
        );
        for ((share, (low, high)), what) in
            got.iter().zip(bound).zip(["free", "occupied", "unknown"])
        {
            assert!(
                (low..=high).contains(share),
                "{}: {what} share {share} outside [{low}, {high}]",
                map.name
            );
        }
    }
}

#[test]
fn the_shipped_maps_last_image_row_is_grid_row_0() {
    for map in &SHIPPED {
        let read = read(&shipped_yaml(map.name)).unwrap();
        let grid = &read.grid;
        // Binary 8-bit PGM: the pixels are the file's last width × height
        // bytes, the top row first.
        let bytes = std::fs::read(&read.image).unwrap();
        let data = &bytes[bytes.len() - grid.width * grid.height..];
        let expect = |p: u8| match p {
            0 => Occupied,
            254 | 255 => Free,
            205 => map.grey_205,
            other => panic!("{}: unexpected grey {other}", map.name),
        };
        let top = &data[..grid.width];
        let bottom = &data[data.len() - grid.width..];
        for i in 0..grid.width {
            assert_eq!(grid.get(i, 0), expect(bottom[i]), "{} column {i}", map.name);
            assert_eq!(
                grid.get(i, grid.height - 1),
                expect(top[i]),
                "{} column {i}",
                map.name
            );
        }
        // Rows differ somewhere, so a missing flip would show.
        let rows: Vec<&[u8]> = data.chunks(grid.width).collect();
        assert!(
            rows.iter().zip(rows.iter().rev()).any(|(a, b)| a != b),
            "{}",
            map.name
        );
    }
}

#[test]
fn resampling_a_shipped_map_keeps_every_obstacle() {
    const CELL_M: f64 = 0.1;
    let source = read(&shipped_yaml("warehouse")).unwrap().grid;
    let coarse = source.resample_conservative(CELL_M);
    // 1006 × 0.03 = 30.18 m and 1674 × 0.03 = 50.22 m, on 0.1 m cells.
    assert_eq!((coarse.width, coarse.height), (302, 503));
    for j in 0..source.height {
        for i in 0..source.width {
            let centre = source.cell_box(i, j).min + Vec2::repeat(source.resolution_m / 2.0);
            let at = (centre - coarse.origin) / CELL_M;
            let target = coarse.get(at.x as usize, at.y as usize);
            match source.get(i, j) {
                Occupied => assert_eq!(target, Occupied),
                Unknown => assert_ne!(target, Free),
                Free => {}
            }
        }
    }
}
