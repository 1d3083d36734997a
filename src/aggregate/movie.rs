//! Movies of a growth run: one picture per grain frame of its growth file (grains as disks of
//! their outer radius, shaded by the frame's contact-force sum; the root frame of the same time
//! as a red chain of capsules), written as an animated GIF (plotters), and as MP4 when `ffmpeg`
//! is on PATH. Without grain frames (`grain_frame_every = 0`) the grains are the final state.

use crate::error::{Error, Result};
use crate::storage::h5util::{read_attr_u64, read_flat, read_vec2};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One picture: grain centres and radii, a shade per grain (0..1), the root's elements.
struct Frame {
    time_s: f64,
    grains: Vec<[f64; 2]>,
    shade: Vec<f64>,
    base: Vec<[f64; 2]>,
    end: Vec<[f64; 2]>,
}

/// The frames of a growth file, and the grains' radii and the root's radius, m.
struct Film {
    frames: Vec<Frame>,
    radius: Vec<f64>,
    root_radius_m: f64,
}

fn read_film(h5: &Path) -> Result<Film> {
    let f = crate::storage::soil_file::open_checked(h5, &["growth"])?;
    let grains = f.group("grains")?;
    let n = read_attr_u64(&grains, "count")? as usize;
    let radius: Vec<f64> = read_flat(&grains, "radius", &[n])?;
    let root = f.group("root")?;
    // (Files written by hand may lack it: draw the default root radius then.)
    let root_radius_m = crate::storage::h5util::read_attr_f64(&root, "radius_m")
        .unwrap_or_else(|_| crate::root::RootConfig::default().radius_m);
    let fr = f.group("root/frames")?;
    let t: Vec<f64> = read_flat(&fr, "time", &[usize::MAX])?;
    let off: Vec<u64> = read_flat(&fr, "offset", &[t.len() + 1])?;
    let total = *off.last().unwrap_or(&0) as usize;
    let (fb, fe) = (
        read_vec2(&fr, "base", total)?,
        read_vec2(&fr, "end", total)?,
    );
    let root_of = |k: usize| {
        let (a, b) = (off[k] as usize, off[k + 1] as usize);
        (fb[a..b].to_vec(), fe[a..b].to_vec())
    };
    let mut frames = Vec::new();
    match f.group("grain_frames") {
        Ok(g) if read_attr_u64(&g, "count")? > 0 => {
            let m = read_attr_u64(&g, "count")? as usize;
            let rf: Vec<u64> = read_flat(&g, "root_frame", &[m])?;
            let pos: Vec<f64> = read_flat(&g, "position", &[m, n, 2])?;
            let force: Vec<f64> = read_flat(&g, "contact_force", &[m, n])?;
            // One shade scale for the whole film: the 98th percentile of the force sums.
            let mut sorted: Vec<f64> = force.iter().copied().filter(|x| x.is_finite()).collect();
            sorted.sort_by(f64::total_cmp);
            let scale = sorted
                .get((0.98 * sorted.len() as f64) as usize)
                .copied()
                .filter(|x| *x > 0.0)
                .unwrap_or(1.0);
            for (k, &r) in rf.iter().enumerate() {
                let (base, end) = root_of(r as usize);
                frames.push(Frame {
                    time_s: t[r as usize],
                    grains: pos[2 * n * k..2 * n * (k + 1)]
                        .chunks_exact(2)
                        .map(|c| [c[0], c[1]])
                        .collect(),
                    shade: force[n * k..n * (k + 1)]
                        .iter()
                        .map(|x| (x / scale).clamp(0.0, 1.0))
                        .collect(),
                    base,
                    end,
                });
            }
        }
        _ => {
            let pos = read_vec2(&grains, "position", n)?;
            for (k, &time_s) in t.iter().enumerate() {
                let (base, end) = root_of(k);
                frames.push(Frame {
                    time_s,
                    grains: pos.clone(),
                    shade: vec![0.0; n],
                    base,
                    end,
                });
            }
        }
    }
    if frames.is_empty() {
        return Err(Error::bad_file(h5.display(), "no frames to show"));
    }
    Ok(Film {
        frames,
        radius,
        root_radius_m,
    })
}

/// Draws one frame on `area` (box `[x0, x1] × [y0, y1]`, m).
fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    film: &Film,
    fr: &Frame,
    bounds: [f64; 4],
) -> std::result::Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    area.fill(&WHITE)?;
    let (w, h) = area.dim_in_pixel();
    let [x0, x1, y0, y1] = bounds;
    let px_per_m = (w as f64 / (x1 - x0)).min(h as f64 / (y1 - y0));
    let to_px = |p: [f64; 2]| {
        (
            ((p[0] - x0) * px_per_m) as i32,
            (h as f64 - (p[1] - y0) * px_per_m) as i32,
        )
    };
    for ((p, r), s) in fr.grains.iter().zip(&film.radius).zip(&fr.shade) {
        // Light grey at rest, towards dark blue with the contact-force sum.
        let c = RGBColor(
            (210.0 - 180.0 * s) as u8,
            (210.0 - 150.0 * s) as u8,
            (210.0 - 60.0 * s) as u8,
        );
        let rr = ((r * px_per_m) as i32).max(1);
        area.draw(&Circle::new(to_px(*p), rr, c.filled()))?;
    }
    let stroke = ((2.0 * film.root_radius_m * px_per_m) as u32).max(2);
    for (b, e) in fr.base.iter().zip(&fr.end) {
        area.draw(&PathElement::new(
            vec![to_px(*b), to_px(*e)],
            RGBColor(200, 30, 30).stroke_width(stroke),
        ))?;
    }
    super::figures::register_font();
    area.draw(&Text::new(
        format!("t = {:.3} s", fr.time_s),
        (6, 6),
        ("sans-serif", (h / 18).max(10)).into_font(),
    ))?;
    Ok(())
}

/// Bounding box of every frame's grains and root, m.
fn bounds(film: &Film) -> [f64; 4] {
    let rmax = film.radius.iter().copied().fold(0.0, f64::max);
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for fr in &film.frames {
        for p in fr.grains.iter().chain(&fr.base).chain(&fr.end) {
            b = [
                b[0].min(p[0]),
                b[1].max(p[0]),
                b[2].min(p[1]),
                b[3].max(p[1]),
            ];
        }
    }
    [b[0] - rmax, b[1] + rmax, b[2] - rmax, b[3] + rmax]
}

/// Writes the animated GIF `out` of the growth file `h5`: `width` pixels wide, `delay_ms` per
/// frame. Returns the number of frames.
pub fn write_gif(h5: &Path, out: &Path, width: u32, delay_ms: u32) -> Result<usize> {
    let film = read_film(h5)?;
    let b = bounds(&film);
    let height = ((width as f64) * (b[3] - b[2]) / (b[1] - b[0]))
        .ceil()
        .max(16.0) as u32;
    let e = |e: Box<dyn std::error::Error>| Error::Other(format!("movie {}: {e}", out.display()));
    crate::storage::atomic::write_with(out, None, |tmp| {
        let root = BitMapBackend::gif(tmp, (width, height), delay_ms)
            .map_err(|x| e(Box::new(x)))?
            .into_drawing_area();
        for fr in &film.frames {
            draw(&root, &film, fr, b).map_err(e)?;
            root.present().map_err(|x| e(Box::new(x)))?;
        }
        Ok(())
    })?;
    Ok(film.frames.len())
}

/// Converts the GIF to MP4 beside it with ffmpeg, if ffmpeg is on PATH; returns the MP4's path.
pub fn gif_to_mp4(gif: &Path) -> Result<Option<PathBuf>> {
    use crate::storage::child::SafeCommand;
    let have = SafeCommand::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        return Ok(None);
    }
    let mp4 = gif.with_extension("mp4");
    crate::storage::atomic::write_with(&mp4, None, |tmp| {
        let s = SafeCommand::new("ffmpeg")
            .args(["-y", "-loglevel", "error", "-i"])
            .arg(gif)
            .args(["-movflags", "faststart", "-pix_fmt", "yuv420p"])
            .args(["-vf", "scale=trunc(iw/2)*2:trunc(ih/2)*2", "-f", "mp4"])
            .arg(tmp)
            .status()?;
        if s.success() {
            Ok(())
        } else {
            Err(Error::Other(format!(
                "ffmpeg failed ({s}) converting {}",
                gif.display()
            )))
        }
    })?;
    Ok(Some(mp4))
}

/// A cell's movie thumbnail in the report.
pub struct Thumbnail {
    pub beta: f64,
    pub protocol: String,
    pub kb_n_m: f64,
    pub id: String,
    /// Path relative to the folder, `figures/movie_<id>.gif`.
    pub file: String,
}

/// Width of the report's movie thumbnails, pixels.
pub const THUMBNAIL_WIDTH_PX: u32 = 200;

/// Writes `DIR/figures/movie_<id>.gif` (small) for the lowest-seed growth run of every cell
/// (β, protocol, K_b), in the order of the collected runs.
pub fn cell_thumbnails(dir: &Path, c: &super::Collected) -> Result<Vec<Thumbnail>> {
    let mut firsts: Vec<&super::GrowthRun> = Vec::new();
    for g in c.local_growth() {
        let same = |f: &&mut &super::GrowthRun| {
            f.beta == g.beta && f.protocol == g.protocol && f.kb_n_m == g.kb_n_m
        };
        match firsts.iter_mut().find(same) {
            Some(f) if g.seed < f.seed => *f = g,
            Some(_) => {}
            None => firsts.push(g),
        }
    }
    std::fs::create_dir_all(dir.join("figures"))?;
    let mut out = Vec::new();
    for g in firsts {
        let h5 = dir.join("runs").join(&g.id).join("growth.h5");
        let file = format!("figures/movie_{}.gif", g.id);
        write_gif(&h5, &dir.join(&file), THUMBNAIL_WIDTH_PX, 250)?;
        out.push(Thumbnail {
            beta: g.beta,
            protocol: g.protocol.clone(),
            kb_n_m: g.kb_n_m,
            id: g.id.clone(),
            file,
        });
    }
    Ok(out)
}
