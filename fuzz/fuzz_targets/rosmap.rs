//! A ROS map (`maps::ros::parse`): the YAML text, then a NUL byte, then
//! the image file's bytes, which the loader hands over whatever path the
//! YAML names. Any input must give a map or an error, never a panic or a
//! hang.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

/// Ends the YAML text: YAML has no raw NUL, so none is lost.
const SEPARATOR: u8 = 0;

fuzz_target!(|data: &[u8]| {
    let (yaml, image) = match data.iter().position(|&b| b == SEPARATOR) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[][..]),
    };
    // The reader reads the YAML as UTF-8 and refuses it otherwise.
    let Ok(yaml) = std::str::from_utf8(yaml) else {
        return;
    };
    let _ = wtln::maps::ros::parse(yaml, Path::new("fuzz.yaml"), |_| Ok(image.to_vec()));
});
