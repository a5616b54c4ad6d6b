//! The vector-field pictures: both files written, the PNG decodes at the right size and shows the
//! field, the SVG carries the titles and trajectories, and bad input never panics.

use std::path::Path;

use fluentpick_demo::plot::{
    FieldSample, Panel, PlotError, PlotOptions, Trajectory, TrajectoryStyle, grid, render,
    render_with,
};

/// A field pulling towards `goal`, like an attractor around a demonstration.
fn field_towards(goal: [f64; 2], scale: f64) -> Vec<FieldSample> {
    grid(-0.2, 0.6, -0.3, 0.3, 9)
        .into_iter()
        .map(|p| FieldSample {
            position: p,
            vector: [scale * (goal[0] - p[0]), scale * (goal[1] - p[1])],
        })
        .collect()
}

fn line(from: [f64; 2], to: [f64; 2], n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64;
            [
                from[0] + s * (to[0] - from[0]),
                from[1] + s * (to[1] - from[1]),
            ]
        })
        .collect()
}

fn two_panels() -> Vec<Panel> {
    let markers = vec![
        ([0.4, 0.1], "object".to_string()),
        ([0.5, -0.2], "goal".to_string()),
    ];
    vec![
        Panel {
            title: "Before training".into(),
            field: field_towards([0.4, 0.1], 1.0),
            trajectories: vec![Trajectory {
                label: "demonstrated".into(),
                points: line([-0.1, -0.2], [0.4, 0.1], 12),
                style: TrajectoryStyle::Demonstrated,
            }],
            markers: markers.clone(),
        },
        Panel {
            title: "After training".into(),
            field: field_towards([0.4, 0.1], 2.5),
            trajectories: vec![Trajectory {
                label: "executed".into(),
                points: line([-0.1, -0.2], [0.45, 0.12], 7),
                style: TrajectoryStyle::Executed,
            }],
            markers,
        },
    ]
}

/// Decodes an RGB(A) PNG into (width, height, pixels as RGB).
fn decode_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected colour type {other:?}"),
    };
    let pixels = buf[..info.buffer_size()]
        .chunks_exact(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, pixels)
}

/// Viridis colours have a dominant blue-green with little red at the low end and little blue at the
/// high end; a pixel is "low" or "high" of the scale by these crude tests.
fn is_low_viridis(p: [u8; 3]) -> bool {
    p[0] < 90 && p[2] > 70 && p[2] > p[1]
}
fn is_high_viridis(p: [u8; 3]) -> bool {
    p[0] > 120 && p[1] > 190 && p[2] < 90
}

#[test]
fn writes_png_and_svg_with_titles_trajectories_and_colour_scale() {
    let dir = tempfile::tempdir().unwrap();
    // FLUENTPICK_PLOT_DIR=DIR keeps the pictures there for looking at them
    let out = std::env::var_os("FLUENTPICK_PLOT_DIR")
        .map(Into::into)
        .unwrap_or_else(|| dir.path().join("pictures"));
    let files = render(&two_panels(), &out, "vector_field").unwrap();
    assert_eq!(
        files,
        vec![out.join("vector_field.png"), out.join("vector_field.svg")]
    );

    let opts = PlotOptions::default();
    let (w, h, pixels) = decode_png(&files[0]);
    assert_eq!(
        (w, h),
        (
            2 * opts.panel_size.0 + opts.colour_bar_width,
            opts.panel_size.1
        )
    );
    let white = pixels.iter().filter(|&&p| p == [255, 255, 255]).count();
    assert!(
        white < pixels.len() * 97 / 100,
        "PNG is nearly blank: {white} white pixels"
    );
    // the field and the colour bar span the viridis scale, and the trajectories are drawn
    assert!(pixels.iter().filter(|&&p| is_low_viridis(p)).count() > 200);
    assert!(pixels.iter().filter(|&&p| is_high_viridis(p)).count() > 200);
    let red = pixels.iter().filter(|&&p| p == [214, 39, 40]).count();
    assert!(
        red > 100,
        "executed trajectory missing from the PNG ({red} red pixels)"
    );
    // text is rendered with the embedded font: dark pixels in the title strip of each panel
    let dark_title = |x0: u32, x1: u32| {
        (0..44u32)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| pixels[(y * w + x) as usize][0] < 100)
            .count()
    };
    assert!(
        dark_title(0, opts.panel_size.0) > 100,
        "no title text in panel 1"
    );
    assert!(
        dark_title(opts.panel_size.0, 2 * opts.panel_size.0) > 100,
        "no title text in panel 2"
    );

    let svg = std::fs::read_to_string(&files[1]).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    for text in [
        "Before training",
        "After training",
        "demonstrated",
        "executed",
        "object",
        "goal",
    ] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    assert!(
        svg.contains("x [m]") && svg.contains("y [m]"),
        "axis labels missing"
    );
    assert!(
        svg.contains("attractor magnitude"),
        "colour bar label missing"
    );
    // the trajectories are polylines in their colours (the arrows are two-point paths)
    let polylines: Vec<&str> = svg.split("<polyline").skip(1).collect();
    let long = |colour: &str| {
        polylines.iter().any(|p| {
            let attrs = &p[..p.find("/>").unwrap()];
            let points = attrs
                .split("points=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap();
            attrs.contains(colour) && points.split_whitespace().count() >= 7
        })
    };
    assert!(long("#141414"), "demonstrated polyline missing");
    assert!(long("#D62728"), "executed polyline missing");
    assert!(!out.join("vector_field.png.tmp").exists());
}

#[test]
fn empty_panels_still_draw_axes() {
    let dir = tempfile::tempdir().unwrap();
    let panels = vec![
        Panel::default(),
        Panel {
            title: "nothing yet: a < b & c".into(),
            ..Panel::default()
        },
    ];
    let files = render(&panels, dir.path(), "empty").unwrap();
    let (w, h, pixels) = decode_png(&files[0]);
    assert_eq!((w, h), (2 * 620 + 130, 600));
    assert!(pixels.iter().any(|&p| p[0] < 60), "no axes drawn");
    // titles are escaped, so the SVG stays well-formed
    assert!(
        std::fs::read_to_string(&files[1])
            .unwrap()
            .contains("nothing yet: a &lt; b &amp; c")
    );
}

#[test]
fn non_finite_values_are_skipped_and_counted() {
    let mut panels = two_panels();
    panels[0].field.push(FieldSample {
        position: [f64::NAN, 0.0],
        vector: [1.0, 0.0],
    });
    panels[1].field.push(FieldSample {
        position: [0.0, 0.0],
        vector: [f64::INFINITY, 0.0],
    });
    panels[1].field.push(FieldSample {
        position: [0.1, 0.0],
        vector: [0.0, f64::NAN],
    });
    panels[1].trajectories[0]
        .points
        .insert(3, [f64::NAN, f64::NAN]);
    panels[0]
        .markers
        .push(([0.0, f64::NEG_INFINITY], "lost".into()));
    // a field that is entirely NaN, and one of zero vectors, must not disturb the others
    panels.push(Panel {
        title: "all invalid".into(),
        field: vec![
            FieldSample {
                position: [f64::NAN; 2],
                vector: [f64::NAN; 2]
            };
            5
        ],
        ..Panel::default()
    });
    panels.push(Panel {
        title: "converged".into(),
        field: field_towards([0.0, 0.0], 0.0),
        ..Panel::default()
    });
    let dir = tempfile::tempdir().unwrap();
    let opts = PlotOptions {
        panel_size: (400, 380),
        colour_bar_width: 110,
        ..PlotOptions::default()
    };
    let r = render_with(&panels, dir.path(), "nan", &opts).unwrap();
    assert_eq!(
        (r.skipped_samples, r.skipped_points, r.skipped_markers),
        (8, 1, 1)
    );
    let (w, h, _) = decode_png(&r.files[0]);
    assert_eq!((w, h), (4 * 400 + 110, 380));
    let svg = std::fs::read_to_string(&r.files[1]).unwrap();
    assert!(
        !svg.contains("NaN") && !svg.contains("inf"),
        "non-finite coordinates leaked"
    );
    assert!(!svg.contains("lost"));
}

#[test]
fn bad_arguments_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    assert!(matches!(
        render(&[], dir.path(), "x"),
        Err(PlotError::NoPanels)
    ));
    for stem in ["", "a/b", ".."] {
        assert!(matches!(
            render(&two_panels(), dir.path(), stem),
            Err(PlotError::BadStem(_))
        ));
    }
    let tiny = PlotOptions {
        panel_size: (10, 10),
        ..PlotOptions::default()
    };
    assert!(matches!(
        render_with(&two_panels(), dir.path(), "x", &tiny),
        Err(PlotError::BadSize { .. })
    ));
    // the output directory is a file: an I/O error naming it, not a panic
    let file = dir.path().join("file");
    std::fs::write(&file, b"").unwrap();
    let err = render(&two_panels(), &file, "x").unwrap_err();
    assert!(
        matches!(err, PlotError::Io { .. }) && err.to_string().contains("file"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "nothing else written"
    );
}

#[test]
fn grid_covers_the_rectangle_row_by_row() {
    let g = grid(0.0, 1.0, -1.0, 1.0, 3);
    assert_eq!(g.len(), 9);
    assert_eq!(g[0], [0.0, -1.0]);
    assert_eq!(g[1], [0.5, -1.0]);
    assert_eq!(g[3], [0.0, 0.0]);
    assert_eq!(g[8], [1.0, 1.0]);
    assert_eq!(grid(0.0, 2.0, 0.0, 4.0, 1), vec![[1.0, 2.0]]);
    assert!(grid(0.0, 1.0, 0.0, 1.0, 0).is_empty());
    assert!(grid(0.0, f64::NAN, 0.0, 1.0, 4).is_empty());
}
