//! `rootdem movie` (issue 13, item 2): one GIF frame per grain frame of the growth file, of the
//! asked width, showing the root (red) growing: its red pixel count rises from first to last.

mod common;

use rootdem::scenes::grow::Growth;
use rootdem::scenes::grow::file::write_growth;

/// A root growing through two columns of three grains.
fn growth() -> Growth {
    let r = 1.5e-3;
    let pos: Vec<[f64; 2]> = (0..6)
        .map(|k| {
            [
                (k % 2) as f64 * 6e-3 - 3e-3,
                -4e-3 - 3.2e-3 * (k / 2) as f64,
            ]
        })
        .collect();
    let mut g = common::root_into_grains(pos, r, 8e-3, 1);
    common::finish(&mut g);
    g
}

fn red_pixels(frame: &gif::Frame, palette: &[u8]) -> usize {
    frame
        .buffer
        .iter()
        .filter(|&&i| {
            let c = &palette[3 * i as usize..3 * i as usize + 3];
            c[0] > 150 && c[1] < 80 && c[2] < 80
        })
        .count()
}

#[test]
fn movie_has_one_frame_per_grain_frame_and_shows_the_root_growing() {
    let g = growth();
    let frames = g.grain_frames.root_frame.len();
    assert!(frames >= 5);
    let dir = common::tmpdir("movie");
    let h5 = dir.join("g.h5");
    write_growth(&h5, &g, &Vec::new(), &Vec::new()).unwrap();
    let out = common::command(env!("CARGO_BIN_EXE_rootdem"))
        .args(["movie", h5.to_str().unwrap(), "--width-px", "120"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts
        .read_info(std::fs::File::open(dir.join("g.gif")).unwrap())
        .unwrap();
    assert_eq!(d.width(), 120);
    let global = d.global_palette().map(|p| p.to_vec());
    let mut reds = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        let pal = f.palette.clone().or_else(|| global.clone()).unwrap();
        reds.push(red_pixels(f, &pal));
    }
    assert_eq!(reds.len(), frames);
    assert!(reds[0] > 0 && reds[frames - 1] > 2 * reds[0], "{reds:?}");
    if have_tool("ffmpeg") && have_tool("ffprobe") {
        check_mp4(&dir.join("g.mp4"), frames, (120, d.height()));
    }
    // A second run does not overwrite unasked (exit 2); --force does.
    let again = common::command(env!("CARGO_BIN_EXE_rootdem"))
        .args(["movie", h5.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
}

/// Whether `tool` runs here. Where it does not, the test says it skips what needs it; under CI
/// (`ROOTDEM_CI` set: .ci/run installs ffmpeg) a missing tool is a failure, not a skip.
fn have_tool(tool: &str) -> bool {
    let ok = common::command(tool)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("ROOTDEM_CI").is_none(),
            "{tool} is not on PATH and ROOTDEM_CI is set: CI must test the MP4 movie"
        );
        eprintln!("movie test: SKIPPED the MP4 checks: {tool} is not on PATH");
    }
    ok
}

/// The MP4 beside the GIF, as ffprobe (not the program) reads it: an H.264 stream of the GIF's
/// size rounded down to even pixels (yuv420p), holding every frame of the GIF.
fn check_mp4(mp4: &std::path::Path, frames: usize, gif_size: (u16, u16)) {
    let out = common::command("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=codec_name,width,height,nb_read_frames",
        ])
        .args(["-of", "default=noprint_wrappers=1"])
        .arg(mp4)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let field = |k: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{k}=")))
            .unwrap_or_else(|| panic!("no {k} in {text}"))
            .to_string()
    };
    let even = |n: u16| (n - n % 2).to_string();
    assert_eq!(field("codec_name"), "h264", "{text}");
    assert_eq!(field("width"), even(gif_size.0), "{text}");
    assert_eq!(field("height"), even(gif_size.1), "{text}");
    assert_eq!(field("nb_read_frames"), frames.to_string(), "{text}");
}
