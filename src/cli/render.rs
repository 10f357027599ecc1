//! `render`: one episode drawn as a figure of its end and/or an animation,
//! its output paths checked before anything runs.

use std::path::Path;

use anyhow::bail;

use super::RenderArgs;
use crate::planners::PlannerFiles;
use crate::publish::{self, Drawings};

pub(super) fn render(args: RenderArgs) -> anyhow::Result<()> {
    check_render_paths(args.out.as_deref(), args.animate.as_deref())?;
    let (scenario, scene) = args.map.load()?;
    let files = PlannerFiles::dir_or_built_in(args.planners_dir.as_deref())?;
    let drawings = Drawings {
        figure: args.out.as_deref(),
        animation: args.animate.as_deref(),
    };
    publish::draw_episode(
        &scene,
        &scenario.experiment,
        &args.planner,
        &files,
        drawings,
    )?;
    if let Some(png) = &args.out {
        println!(
            "wrote {} and {}",
            png.with_extension("png").display(),
            png.with_extension("svg").display()
        );
    }
    if let Some(gif) = &args.animate {
        println!("wrote {}", gif.display());
    }
    Ok(())
}

/// Refuses drawing paths that name no file of their own: a folder (`.`
/// would make a hidden `..png`), or one path for both the figure and
/// the animation, which would overwrite one with the other.
fn check_render_paths(figure: Option<&Path>, animation: Option<&Path>) -> anyhow::Result<()> {
    for (option, path) in [("--out", figure), ("--animate", animation)] {
        let Some(path) = path else { continue };
        let named = path
            .file_stem()
            .is_some_and(|stem| !stem.to_string_lossy().starts_with('.'));
        if path.is_dir() || !named {
            bail!(
                "{option} {} is a folder, not a file to write: give a file name, e.g. {option} {}",
                path.display(),
                path.join(if option == "--out" {
                    "episode.png"
                } else {
                    "episode.gif"
                })
                .display()
            );
        }
    }
    if let (Some(png), Some(gif)) = (figure, animation) {
        if png.with_extension("png") == gif || png.with_extension("svg") == gif {
            bail!(
                "--out {} and --animate {} would write the same file: give the animation its own name (e.g. {})",
                png.display(),
                gif.display(),
                gif.with_extension("gif").display()
            );
        }
    }
    Ok(())
}
