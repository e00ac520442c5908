//! `phcf plot`: every figure renders as a valid PNG and SVG of the documented size, and a run
//! folder without the files a figure needs is a bad input that names the flag to add.

use crate::util::*;
use std::path::Path;

/// The figures and their documented pixel sizes (README, "Figures").
const FIGURES: [(&str, u32, u32); 3] =
    [("spacetime", 1200, 640), ("timeseries", 1200, 960), ("histogram", 1500, 540)];

/// A short closed-loop run of 6 replicas, with `extra` flags.
fn small_run(out: &Path, extra: &[&str]) {
    let file = scenario("closed-loop");
    let mut args = vec![
        "run",
        file.to_str().unwrap(),
        "--replicas",
        "6",
        "--set",
        "time.horizon=3",
        "--set",
        "analysis.stationary_from=1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    phcf_ok(&args);
}

/// The width and height of a PNG from its IHDR chunk, which must come first (PNG spec 11.2.2).
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[8..12], &13u32.to_be_bytes(), "IHDR length");
    assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    assert_eq!(bytes[24], 8, "bit depth");
    assert_eq!(bytes[25], 2, "colour type RGB");
    assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND", "ends with IEND");
    (be(16), be(20))
}

/// A simple well-formedness check of an SVG document: it starts with `<svg` and its tags
/// nest and close (no comments, CDATA or processing instructions are expected).
fn check_svg(text: &str, width: u32, height: u32) {
    assert!(text.starts_with("<svg"), "starts with <svg: {}", &text[..40.min(text.len())]);
    let head = &text[..text.find('>').expect("a closed <svg> tag")];
    assert!(head.contains(&format!("width=\"{width}\"")), "{head}");
    assert!(head.contains(&format!("height=\"{height}\"")), "{head}");
    let mut stack: Vec<&str> = Vec::new();
    let mut rest = text;
    while let Some(open) = rest.find('<') {
        let close = rest[open..].find('>').expect("every tag closes") + open;
        let tag = &rest[open + 1..close];
        assert!(!tag.contains('<'), "a '<' inside a tag: {tag}");
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop(), Some(name.trim()), "closing tag");
        } else if !tag.ends_with('/') {
            stack.push(tag.split_whitespace().next().expect("a tag name"));
        }
        rest = &rest[close + 1..];
    }
    assert!(stack.is_empty(), "unclosed tags: {stack:?}");
    assert!(text.trim_end().ends_with("</svg>"));
}

#[test]
fn every_figure_is_a_png_and_an_svg_of_the_documented_size() {
    let dir = temp_dir("plot");
    let (run, figs) = (dir.join("run"), dir.join("figures"));
    small_run(&run, &["--trajectories", "2", "--per-replica"]);
    let out = phcf_ok(&["plot", run.to_str().unwrap(), "--out", figs.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    for (name, w, h) in FIGURES {
        let png = std::fs::read(figs.join(format!("{name}.png"))).expect(name);
        assert_eq!(png_size(&png), (w, h), "{name}.png");
        let svg = std::fs::read_to_string(figs.join(format!("{name}.svg"))).expect(name);
        check_svg(&svg, w, h);
        assert!(stdout.contains(&format!("{name}.png")), "{stdout}");
    }
    let left: Vec<_> = std::fs::read_dir(&figs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");

    // The default output folder is the run folder; another replica draws too.
    phcf_ok(&["plot", run.to_str().unwrap(), "--replica", "1", "--figure", "spacetime"]);
    let png = std::fs::read(run.join("spacetime.png")).unwrap();
    assert_eq!(png_size(&png), (1200, 640));
    // A replica whose trajectories were not kept: the other figures draw, stderr names the
    // flag; asked for the space-time diagram alone, it is a bad input.
    let partly = phcf_ok(&["plot", run.to_str().unwrap(), "--replica", "2"]);
    let msg = String::from_utf8_lossy(&partly.stderr);
    assert!(msg.contains("--trajectories 3") && msg.lines().count() == 1, "{msg}");
    assert!(String::from_utf8_lossy(&partly.stdout).contains("timeseries.png"));
    let refused = phcf(&["plot", run.to_str().unwrap(), "--replica", "2", "--figure", "spacetime"]);
    assert_eq!(refused.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert!(msg.contains("--trajectories 3") && msg.lines().count() == 1, "{msg}");
}

#[test]
fn the_default_run_draws_every_figure() {
    // `phcf run` keeps replica 0's trajectories by default: the space-time diagram, and the
    // time series of replica 0 from them (no replicas.parquet).
    let dir = temp_dir("plot-default");
    let (run, figs) = (dir.join("run"), dir.join("figures"));
    small_run(&run, &[]);
    assert!(run.join("trajectories.parquet").is_file() && !run.join("replicas.parquet").exists());
    let out = phcf_ok(&["plot", run.to_str().unwrap(), "--out", figs.to_str().unwrap()]);
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    for (name, w, h) in FIGURES {
        let png = std::fs::read(figs.join(format!("{name}.png"))).expect(name);
        assert_eq!(png_size(&png), (w, h), "{name}.png");
    }
}

#[test]
fn a_folder_without_the_files_a_figure_needs_draws_the_others() {
    let dir = temp_dir("plot-missing");
    let (run, figs) = (dir.join("run"), dir.join("figures"));
    small_run(&run, &["--trajectories", "0"]);
    let plot = |extra: &[&str]| {
        let mut args = vec!["plot", run.to_str().unwrap(), "--out", figs.to_str().unwrap()];
        args.extend_from_slice(extra);
        phcf(&args)
    };
    // Nothing it was asked for can be drawn: a bad input, one line, nothing written.
    for (extra, flags) in [
        (&["--figure", "spacetime"][..], &["run with --trajectories K to draw the space-time"][..]),
        (&["--figure", "timeseries"][..], &["run with --per-replica or --trajectories 1"][..]),
        (&["--figure", "spacetime,timeseries"][..], &["--trajectories K", "--per-replica"][..]),
    ] {
        let refused = plot(extra);
        assert_eq!(refused.status.code(), Some(2), "{extra:?}");
        let msg = String::from_utf8_lossy(&refused.stderr);
        assert!(flags.iter().all(|f| msg.contains(f)) && msg.lines().count() == 1, "{msg}");
        assert!(!figs.exists(), "nothing is written on bad input");
    }
    // By default it draws what the folder holds, names the rest on stderr and exits 0.
    let out = plot(&[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("--trajectories K") && msg.contains("--per-replica"), "{msg}");
    assert_eq!(msg.lines().count(), 2, "{msg}");
    assert_eq!(png_size(&std::fs::read(figs.join("histogram.png")).unwrap()), (1500, 540));
    assert!(!figs.join("spacetime.png").exists() && !figs.join("timeseries.png").exists());

    // Not a run folder at all.
    let refused = phcf(&["plot", dir.to_str().unwrap()]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("not a phcf run folder"));
}
