//! `colloc plot` and `colloc run --plot` on the small problem: every figure
//! kind is written as valid SVG (parsed as XML) and PNG (decoded), the two
//! of the same size, with one panel per joint or muscle (panels are counted
//! by their titles, which start with a letter in parentheses), the legend
//! naming every input, and the inputs' colours in the pixels.

mod common;

use std::path::{Path, PathBuf};

use common::cli::{colloc, stdout_and_stderr as text};

/// An SVG's size and the texts of its `<text>` elements.
fn read_svg(path: &Path) -> ((u32, u32), Vec<String>) {
    let src = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&src)
        .unwrap_or_else(|e| panic!("{}: not XML: {e}", path.display()));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{}", path.display());
    let dim = |k: &str| -> u32 { root.attribute(k).unwrap().parse().unwrap() };
    let texts = root
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    ((dim("width"), dim("height")), texts)
}

/// Titles that start with `(a) `, `(b) `, ...
fn panel_titles(texts: &[String]) -> Vec<String> {
    texts
        .iter()
        .filter(|t| {
            let b = t.as_bytes();
            b.len() > 4 && b[0] == b'(' && b[1].is_ascii_lowercase() && b[2] == b')' && b[3] == b' '
        })
        .cloned()
        .collect()
}

/// A PNG's size and its RGB pixels.
fn read_png(path: &Path) -> ((u32, u32), Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    ((info.width, info.height), buf)
}

/// Pixels of exactly this colour.
fn count_colour(rgb: &[u8], c: [u8; 3]) -> usize {
    rgb.chunks(3).filter(|p| *p == c).count()
}

/// The first two series colours (tests pin them: the legend tells them apart).
const BLUE: [u8; 3] = [31, 119, 180];
const RED: [u8; 3] = [214, 39, 40];

/// Checks `dir/stem.{svg,png}`: valid, same size, `panels` panel titles,
/// the legend `labels` present, and pixels of each colour in `colours`.
fn check_figure(dir: &Path, stem: &str, panels: usize, labels: &[&str], colours: &[[u8; 3]]) {
    let ((w, h), texts) = read_svg(&dir.join(format!("{stem}.svg")));
    let titles = panel_titles(&texts);
    assert_eq!(titles.len(), panels, "{stem}: panels {titles:?}");
    for l in labels {
        assert!(
            texts.iter().any(|t| t.contains(l)),
            "{stem}: no legend entry `{l}` in {texts:?}"
        );
    }
    let ((pw, ph), rgb) = read_png(&dir.join(format!("{stem}.png")));
    assert_eq!((pw, ph), (w, h), "{stem}: PNG and SVG sizes differ");
    let white = count_colour(&rgb, [255, 255, 255]);
    let total = (w * h) as usize;
    assert!(white < total * 97 / 100, "{stem}: nearly blank");
    for &c in colours {
        // Each series is a line at least 2 px wide through every panel.
        assert!(
            count_colour(&rgb, c) > 50 * panels,
            "{stem}: colour {c:?} missing"
        );
    }
}

fn run(args: &[&str]) {
    let o = colloc(args, &common::path(""));
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs the small problem with ipopt (`--plot`) and static into `dir`.
fn solutions(dir: &Path) -> (PathBuf, PathBuf) {
    let small = common::small_path();
    let (ip, st) = (dir.join("ipopt"), dir.join("static"));
    run(&["run", s(&small), "-q", "--plot", "--out", s(&ip)]);
    run(&[
        "run",
        s(&small),
        "-q",
        "--solver",
        "static",
        "--out",
        s(&st),
    ]);
    (ip, st)
}

#[test]
fn run_plot_and_plot_draw_every_solution_figure() {
    let dir = tempfile::tempdir().unwrap();
    let (ip, st) = solutions(dir.path());
    // `run --plot`: the four figures beside the solution; the moments
    // against inverse dynamics computed for the run.
    let label = "ipopt trapezoidal, 21 nodes";
    check_figure(&ip, "angles", 1, &[label, "reference (measured)"], &[BLUE]);
    check_figure(
        &ip,
        "moments",
        1,
        &[label, "inverse dynamics", "toe-off, heel strike"],
        &[BLUE],
    );
    check_figure(&ip, "stimulations", 2, &[label], &[BLUE]);
    check_figure(&ip, "forces", 2, &[label], &[BLUE]);

    // `plot`: static against dynamic, overlaid, in the order given.
    let figs = dir.path().join("figs");
    let o = colloc(
        &[
            "plot",
            s(&st),
            s(&ip.join("solution.json")),
            "--out",
            s(&figs),
        ],
        &common::path(""),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("wrote 8 figures"), "{}", text(&o));
    let both = ["static, 21 nodes", label];
    check_figure(&figs, "angles", 1, &both, &[BLUE, RED]);
    check_figure(
        &figs,
        "moments",
        1,
        &[
            "static, 21 nodes: muscle",
            "ipopt trapezoidal, 21 nodes: muscle + passive + damping",
        ],
        &[RED],
    );
    // Each joint's title says how the dynamic moment correlates with
    // inverse dynamics.
    let ((_, _), texts) = read_svg(&figs.join("moments.svg"));
    let titles = panel_titles(&texts);
    assert!(
        !titles.is_empty() && titles.iter().all(|t| t.contains(", r = ")),
        "{titles:?}"
    );
    // Static optimization has no stimulations: only the dynamic input's.
    let ((_, _), texts) = read_svg(&figs.join("stimulations.svg"));
    assert!(!texts.iter().any(|t| t.contains("static")), "{texts:?}");
    check_figure(&figs, "stimulations", 2, &[label], &[RED]);
    check_figure(&figs, "forces", 2, &both, &[BLUE, RED]);
    let ((_, _), texts) = read_svg(&figs.join("forces.svg"));
    let titles = panel_titles(&texts);
    assert_eq!(titles, ["(a) biceps femoris (short head)", "(b) vasti"]);

    // Labels given on the command line.
    let named = dir.path().join("named");
    run(&[
        "plot",
        s(&st),
        s(&ip),
        "--label",
        "SO",
        "--label",
        "DO",
        "--out",
        s(&named),
    ]);
    check_figure(&named, "forces", 2, &["SO", "DO"], &[BLUE, RED]);
}

#[test]
fn plot_draws_a_bench_directorys_convergence_and_mesh_figures() {
    let dir = tempfile::tempdir().unwrap();
    let bench = dir.path().join("bench");
    let o = colloc(
        &[
            "bench",
            s(&common::small_path()),
            "--solvers",
            "ipopt,static",
            "--nodes",
            "11,21",
            "-q",
            "--out",
            s(&bench),
        ],
        &common::path(""),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let figs = dir.path().join("figs");
    run(&["plot", s(&bench), "--out", s(&figs)]);
    // Objective, primal and dual infeasibility, against iteration and time;
    // one line per run with a history (static has none).
    check_figure(
        &figs,
        "convergence",
        6,
        &["ipopt-trapezoidal-11", "ipopt-trapezoidal-21"],
        &[BLUE, RED],
    );
    let ((_, _), texts) = read_svg(&figs.join("convergence.svg"));
    assert!(!texts.iter().any(|t| t.contains("static-11")), "{texts:?}");
    check_figure(
        &figs,
        "mesh",
        3,
        &["ipopt trapezoidal", "static"],
        &[BLUE, RED],
    );
    // A run directory of the bench is a solution input like any other.
    let runs = dir.path().join("runs");
    run(&[
        "plot",
        s(&bench.join("runs/ipopt-trapezoidal-11")),
        s(&bench.join("runs/ipopt-trapezoidal-21")),
        "--out",
        s(&runs),
    ]);
    check_figure(
        &runs,
        "forces",
        2,
        &["ipopt trapezoidal, 11 nodes", "ipopt trapezoidal, 21 nodes"],
        &[BLUE, RED],
    );
}

#[test]
fn bad_plot_inputs_exit_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, "{\"time\": [0, 1], \"muscles\": 3}").unwrap();
    let missing = dir.path().join("missing.json");
    for (args, needle) in [
        (vec!["plot", s(&missing), "--out", s(&out)], "no such file"),
        (
            vec!["plot", s(&empty), "--out", s(&out)],
            "no solution.json",
        ),
        (vec!["plot", s(&broken), "--out", s(&out)], "broken.json"),
        (vec!["plot", s(&broken), "--out", s(&broken)], "broken.json"),
    ] {
        let o = colloc(&args, &common::path(""));
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        assert!(t.contains(needle), "{args:?}: `{needle}` not in {t}");
    }
    assert!(!out.exists(), "no figure directory for bad input");
}
