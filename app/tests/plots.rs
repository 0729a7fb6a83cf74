//! The figure helpers write valid, non-blank PNGs of the documented size, and bad input gives
//! typed errors instead of panics.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use tompc_app::plots::{
    colored_path_chart, line_chart, progress_bar, stacked_panels, stacked_panels_size,
    xy_path_chart, Panel, PlotError, Series, FIGURE_SIZE,
};

/// A fresh folder for this test's files.
fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tompc-plots-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Decodes the PNG at `path` and checks its pixel size and that it is not blank: at least 2 %
/// of the pixels must differ from white (axes, text and curves).
fn assert_png(path: &Path, size: (u32, u32)) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap_or_else(|e| panic!("{} is not a PNG: {e}", path.display()));
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!(
        (info.width, info.height),
        size,
        "pixel size of {}",
        path.display()
    );
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let inked = pixels[..info.buffer_size()]
        .chunks(3)
        .filter(|px| px.iter().any(|&c| c != 255))
        .count();
    let total = (size.0 * size.1) as usize;
    assert!(
        inked * 50 > total,
        "{}: only {inked} of {total} pixels are not white",
        path.display()
    );
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

#[test]
fn line_chart_writes_png() {
    let d = out_dir("line");
    let t = linspace(0.0, 2.0, 200);
    let y: Vec<f64> = t.iter().map(|t| (2.0 * PI * t).sin()).collect();
    let mut r: Vec<f64> = t.iter().map(|t| 0.9 * (2.0 * PI * t).sin()).collect();
    r[50] = f64::NAN; // a gap, not a panic
    let p = d.join("line.png");
    line_chart(
        &p,
        "Joint position",
        "time [s]",
        "q [rad]",
        &[
            Series {
                label: "q",
                x: &t,
                y: &y,
            },
            Series {
                label: "q_ref",
                x: &t,
                y: &r,
            },
            Series {
                label: "empty",
                x: &[],
                y: &[],
            },
        ],
        &[("limit = 0.95 rad", 0.95)],
    )
    .unwrap();
    assert_png(&p, FIGURE_SIZE);
}

#[test]
fn xy_path_chart_writes_png() {
    let d = out_dir("xy");
    let s = linspace(0.0, 2.0 * PI, 300);
    let x: Vec<f64> = s.iter().map(|s| 0.2 * s.cos()).collect();
    let y: Vec<f64> = s.iter().map(|s| 0.1 * (2.0 * s).sin()).collect();
    for equal in [true, false] {
        let p = d.join(format!("xy-{equal}.png"));
        xy_path_chart(
            &p,
            "Lemniscate",
            "x [m]",
            "y [m]",
            &[Series {
                label: "path",
                x: &x,
                y: &y,
            }],
            equal,
        )
        .unwrap();
        assert_png(&p, FIGURE_SIZE);
    }
}

#[test]
fn colored_path_chart_writes_png() {
    let d = out_dir("colored");
    let s = linspace(0.0, 2.0 * PI, 400);
    let x: Vec<f64> = s.iter().map(|s| 0.5 + 0.1 * s.cos()).collect();
    let y: Vec<f64> = s.iter().map(|s| 0.1 * s.sin()).collect();
    let mut c: Vec<f64> = s.iter().map(|s| 10.0 + 5.0 * (3.0 * s).sin()).collect();
    c[7] = f64::NAN;
    let markers = [(0.6, 0.0, true), (0.5, 0.1, false)];
    let p = d.join("colored.png");
    colored_path_chart(
        &p,
        "Force",
        "x [m]",
        "y [m]",
        &x,
        &y,
        &c,
        "force [N]",
        &markers,
    )
    .unwrap();
    assert_png(&p, FIGURE_SIZE);
}

#[test]
fn stacked_panels_writes_png() {
    let d = out_dir("stacked");
    let t = linspace(0.0, 1.0, 100);
    let a: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    let b: Vec<f64> = t.iter().map(|t| t.cos()).collect();
    for n in [2, 3] {
        let panels: Vec<Panel> = (0..n)
            .map(|_| Panel {
                y_label: "torque [Nm]",
                series: vec![
                    Series {
                        label: "a",
                        x: &t,
                        y: &a,
                    },
                    Series {
                        label: "b",
                        x: &t,
                        y: &b,
                    },
                ],
                hlines: vec![("zero", 0.0)],
            })
            .collect();
        let p = d.join(format!("stacked-{n}.png"));
        stacked_panels(&p, "Stacked", "time [s]", &panels).unwrap();
        assert_png(&p, stacked_panels_size(n));
    }
}

#[test]
fn empty_or_nan_only_input_is_a_typed_error() {
    let d = out_dir("empty");
    let p = d.join("x.png");
    let nan = [f64::NAN, f64::NAN];
    let empty = Series {
        label: "e",
        x: &[],
        y: &[],
    };
    let nans = Series {
        label: "n",
        x: &nan,
        y: &nan,
    };
    assert!(matches!(
        line_chart(&p, "t", "x", "y", &[], &[]),
        Err(PlotError::NoData(_))
    ));
    assert!(matches!(
        line_chart(&p, "t", "x", "y", &[empty, nans], &[("h", 1.0)]),
        Err(PlotError::NoData(_))
    ));
    assert!(matches!(
        xy_path_chart(&p, "t", "x", "y", &[empty], true),
        Err(PlotError::NoData(_))
    ));
    assert!(matches!(
        colored_path_chart(&p, "t", "x", "y", &nan, &nan, &nan, "c", &[]),
        Err(PlotError::NoData(_))
    ));
    assert!(matches!(
        colored_path_chart(&p, "t", "x", "y", &[], &[], &[], "c", &[]),
        Err(PlotError::NoData(_))
    ));
    assert!(matches!(
        stacked_panels(&p, "t", "x", &[]),
        Err(PlotError::NoData(_))
    ));
}

#[test]
fn partly_nan_and_flat_input_still_plots() {
    let d = out_dir("nan");
    let x = [0.0, 1.0, f64::NAN, 3.0, 4.0];
    let y = [1.0, 1.0, 1.0, f64::INFINITY, 1.0];
    let p = d.join("flat.png");
    line_chart(
        &p,
        "flat",
        "x [-]",
        "y [-]",
        &[Series {
            label: "",
            x: &x,
            y: &y,
        }],
        &[],
    )
    .unwrap();
    assert_png(&p, FIGURE_SIZE);
    // Constant colour values and a single point.
    let p = d.join("one.png");
    colored_path_chart(
        &p,
        "one",
        "x",
        "y",
        &[1.0],
        &[2.0],
        &[3.0],
        "c",
        &[(1.0, 2.0, true)],
    )
    .unwrap();
    // A panel without data next to one with data.
    let p = d.join("stack.png");
    let panels = [
        Panel {
            y_label: "a",
            series: vec![Series {
                label: "a",
                x: &x,
                y: &y,
            }],
            hlines: vec![],
        },
        Panel {
            y_label: "b",
            series: vec![],
            hlines: vec![("nan", f64::NAN)],
        },
    ];
    stacked_panels(&p, "s", "x", &panels).unwrap();
    assert_png(&p, stacked_panels_size(2));
}

#[test]
fn overflowing_range_is_a_typed_error() {
    let d = out_dir("huge");
    let x = [-f64::MAX, f64::MAX];
    let r = line_chart(
        &d.join("huge.png"),
        "t",
        "x",
        "y",
        &[Series {
            label: "h",
            x: &x,
            y: &x,
        }],
        &[],
    );
    assert!(matches!(r, Err(PlotError::BadRange(_))), "{r:?}");
}

#[test]
fn mismatched_lengths_are_a_typed_error() {
    let d = out_dir("mismatch");
    let p = d.join("x.png");
    let bad = Series {
        label: "bad",
        x: &[0.0, 1.0],
        y: &[0.0],
    };
    assert!(matches!(
        line_chart(&p, "t", "x", "y", &[bad], &[]),
        Err(PlotError::LengthMismatch { x: 2, y: 1, .. })
    ));
    assert!(matches!(
        xy_path_chart(&p, "t", "x", "y", &[bad], false),
        Err(PlotError::LengthMismatch { .. })
    ));
    assert!(matches!(
        colored_path_chart(
            &p,
            "t",
            "x",
            "y",
            &[0.0, 1.0],
            &[0.0, 1.0],
            &[1.0],
            "c",
            &[]
        ),
        Err(PlotError::LengthMismatch { x: 2, y: 1, .. })
    ));
    let panels = [Panel {
        y_label: "a",
        series: vec![bad],
        hlines: vec![],
    }];
    assert!(matches!(
        stacked_panels(&p, "t", "x", &panels),
        Err(PlotError::LengthMismatch { .. })
    ));
    assert!(!p.exists(), "no file for rejected input");
}

#[test]
fn progress_bar_hidden_without_terminal() {
    use std::io::IsTerminal;
    let pb = progress_bar(10, "solving");
    assert_eq!(pb.length(), Some(10));
    assert_eq!(pb.is_hidden(), !std::io::stderr().is_terminal());
    pb.inc(3);
    assert_eq!(pb.position(), 3);
    pb.finish_and_clear();
}

/// Demo figures for a person to look at: `cargo test --release --test plots demo` writes them
/// to `$PLOTS_DEMO_DIR` (default: `plots-demo` in the temporary folder).
#[test]
fn demo_figures() {
    let d = std::env::var("PLOTS_DEMO_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| std::env::temp_dir().join("plots-demo"));
    std::fs::create_dir_all(&d).unwrap();
    let t = linspace(0.0, 4.0, 800);
    let s = linspace(0.0, 2.0 * PI, 600);
    demo_tracking(&d, &t);
    demo_distance(&d, &t);
    demo_lemniscate(&d, &s);
    demo_colored_circle(&d, &s);
    demo_stacked_torques(&d, &t);
    let pngs = std::fs::read_dir(&d)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    assert!(pngs >= 5, "{pngs} demo figures in {}", d.display());
}

/// A sine against its reference over the times `t`.
fn demo_tracking(d: &Path, t: &[f64]) {
    // Sine against its reference.
    let q: Vec<f64> = t
        .iter()
        .map(|t| 0.8 * (1.5 * t).sin() * (1.0 - (-3.0 * t).exp()))
        .collect();
    let qr: Vec<f64> = t.iter().map(|t| 0.8 * (1.5 * t).sin()).collect();
    line_chart(
        &d.join("line_sine.png"),
        "Joint 4 position tracking",
        "time [s]",
        "joint position q4 [rad]",
        &[
            Series {
                label: "q4 (closed loop)",
                x: t,
                y: &q,
            },
            Series {
                label: "q4 reference",
                x: t,
                y: &qr,
            },
        ],
        &[],
    )
    .unwrap();
}

/// A distance dipping towards the threshold over the times `t`.
fn demo_distance(d: &Path, t: &[f64]) {
    // Distance dipping towards the threshold.
    let dist: Vec<f64> = t
        .iter()
        .map(|t| 0.02 + 0.13 * (1.0 - (-(t - 2.0).powi(2) / 0.5).exp()) + 0.002 * (9.0 * t).sin())
        .collect();
    line_chart(
        &d.join("line_distance.png"),
        "End-effector distance to the obstacle",
        "time [s]",
        "distance [m]",
        &[Series {
            label: "d (ToMPC)",
            x: t,
            y: &dist,
        }],
        &[("d_th1 = 0.02 m", 0.02)],
    )
    .unwrap();
}

/// A lemniscate path against its reference, over the parameters `s`.
fn demo_lemniscate(d: &Path, s: &[f64]) {
    // Lemniscate path against its reference.
    let lem = |s: f64, a: f64| {
        let den = 1.0 + s.sin().powi(2);
        (0.45 + a * s.cos() / den, a * s.sin() * s.cos() / den)
    };
    let (rx, ry): (Vec<f64>, Vec<f64>) = s.iter().map(|s| lem(*s, 0.2)).unzip();
    let (px, py): (Vec<f64>, Vec<f64>) = s
        .iter()
        .map(|s| {
            let (x, y) = lem(*s, 0.2);
            (x + 0.006 * (5.0 * s).sin(), y + 0.004 * (3.0 * s).cos())
        })
        .unzip();
    xy_path_chart(
        &d.join("xy_lemniscate.png"),
        "End-effector path in the X-Y plane",
        "X [m]",
        "Y [m]",
        &[
            Series {
                label: "executed path",
                x: &px,
                y: &py,
            },
            Series {
                label: "reference",
                x: &rx,
                y: &ry,
            },
        ],
        true,
    )
    .unwrap();
}

/// A circle coloured by force, with eight targets, over the parameters `s`.
fn demo_colored_circle(d: &Path, s: &[f64]) {
    // Circle coloured by force, with eight targets.
    let cx: Vec<f64> = s.iter().map(|s| 0.5 + 0.1 * s.cos()).collect();
    let cy: Vec<f64> = s.iter().map(|s| 0.1 * s.sin()).collect();
    let f: Vec<f64> = s
        .iter()
        .map(|s| 12.0 + 6.0 * (2.0 * s).sin() + 2.0 * (7.0 * s).cos())
        .collect();
    let markers: Vec<(f64, f64, bool)> = (0..8)
        .map(|k| {
            let a = k as f64 * PI / 4.0;
            (0.5 + 0.1 * a.cos(), 0.1 * a.sin(), k != 3 && k != 6)
        })
        .collect();
    colored_path_chart(
        &d.join("colored_force.png"),
        "Wiping a circle: contact force along the path",
        "X [m]",
        "Y [m]",
        &cx,
        &cy,
        &f,
        "contact force Fz [N]",
        &markers,
    )
    .unwrap();
}

/// Joint torques stacked over the feed-forward share, over the times `t`.
fn demo_stacked_torques(d: &Path, t: &[f64]) {
    // Stacked torques over feed-forward share.
    let tau: Vec<f64> = t.iter().map(|t| -20.0 + 6.0 * (1.2 * t).sin()).collect();
    let tau_des: Vec<f64> = t
        .iter()
        .map(|t| -20.0 + 6.2 * (1.2 * t - 0.05).sin())
        .collect();
    let tau_meas: Vec<f64> = t
        .iter()
        .map(|t| -20.0 + 6.0 * (1.2 * t).sin() + 0.4 * (40.0 * t).sin())
        .collect();
    let share: Vec<f64> = t.iter().map(|t| 85.0 + 10.0 * (0.8 * t).cos()).collect();
    stacked_panels(
        &d.join("stacked_torques.png"),
        "Joint 2 torques",
        "time [s]",
        &[
            Panel {
                y_label: "torque τ2 [Nm]",
                series: vec![
                    Series {
                        label: "τ_mpc",
                        x: t,
                        y: &tau,
                    },
                    Series {
                        label: "τ_des",
                        x: t,
                        y: &tau_des,
                    },
                    Series {
                        label: "τ measured",
                        x: t,
                        y: &tau_meas,
                    },
                ],
                hlines: vec![],
            },
            Panel {
                y_label: "feed-forward share [%]",
                series: vec![Series {
                    label: "τ_mpc / τ_des",
                    x: t,
                    y: &share,
                }],
                hlines: vec![("100 %", 100.0)],
            },
        ],
    )
    .unwrap();
}
