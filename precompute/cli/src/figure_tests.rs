//! Tests of `figure.rs` (a file of their own: the module stays under 800 lines).
use super::*;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facetlod-figure-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn colour_maps_are_ordered_and_centred() {
    assert_eq!(diverging(0.0), [255, 255, 255]);
    assert!(diverging(1.0)[0] > diverging(1.0)[2]); // red end
    assert!(diverging(-1.0)[2] > diverging(-1.0)[0]); // blue end
                                                      // Viridis-like ramp: brightness (sum) grows monotonically.
    let lum = |t: f32| heat(t).iter().map(|&c| c as u32).sum::<u32>();
    let mut last = 0;
    for k in 0..=20 {
        let l = lum(k as f32 / 20.0);
        assert!(l >= last, "heat ramp not monotone at {k}");
        last = l;
    }
}

#[test]
fn images_round_trip_through_png_and_exr() {
    let img = Image::from_vec(4, 2, vec![-1.0, -0.5, 0.0, 0.5, 1.0, 0.25, 0.75, 0.0]).unwrap();
    let p = tmp("signed.png");
    assert_eq!(save_signed(&p, &img, None).unwrap(), 1.0);
    let back = ::image::open(&p).unwrap().to_rgb8();
    assert_eq!(back.dimensions(), (4, 2));
    assert_eq!(back.get_pixel(2, 0).0, [255, 255, 255]);
    let e = tmp("values.exr");
    save_exr(&e, &img).unwrap();
    let back = ::image::open(&e).unwrap().to_rgb32f();
    assert_eq!(back.get_pixel(1, 0).0[0], -0.5);
    let empty = Image::filled(0, 0, 0.0);
    assert!(save_heat(&tmp("empty.png"), &empty).is_err());
}

#[test]
fn plots_are_written() {
    let plot = LinePlot {
        title: "test".into(),
        x_log: true,
        series: vec![Series::line(
            "a",
            vec![(1.0, 0.1), (10.0, 0.5), (100.0, 0.2)],
        )],
        hlines: vec![(0.3, "threshold".into())],
        size: (320, 240),
        ..LinePlot::default()
    };
    let p = tmp("plot.png");
    plot.save_png(&p).unwrap();
    assert_eq!(
        ::image::open(&p).unwrap().to_rgb8().dimensions(),
        (320, 240)
    );
}

/// The legend sits beside the plotting area: a curve along the top right (where the legend
/// used to be drawn, as `tune --plot`'s LOD 2) is visible along its whole length.
#[test]
fn the_legend_covers_no_curve() {
    if !font_available() {
        eprintln!("note: no font; plots have no legend to check");
        return;
    }
    let blue = PALETTE[0];
    let flat: Vec<(f64, f64)> = (0..=60).map(|k| (1.0 + k as f64, 0.93)).collect();
    let plot = LinePlot {
        title: "legend".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        y_range: Some((0.0, 1.0)),
        series: vec![
            // Unnamed, so that its colour is in no legend sample.
            Series::line("", flat),
            Series::line("other", vec![(1.0, 0.1), (61.0, 0.2)]),
            Series::points("marks", vec![(30.0, 0.5)]),
        ],
        hlines: vec![(0.25, "τ = 0.25".into()), (0.5, "τ = 0.5".into())],
        ..LinePlot::default()
    };
    let p = tmp("legend.png");
    plot.save_png(&p).unwrap();
    let img = ::image::open(&p).unwrap().to_rgb8();
    let has = |x: u32| (0..img.height()).any(|y| img.get_pixel(x, y).0 == [blue.0, blue.1, blue.2]);
    let cols: Vec<u32> = (0..img.width()).filter(|&x| has(x)).collect();
    let (first, last) = (cols[0], *cols.last().unwrap());
    assert!(last - first > img.width() / 2, "{first}..{last}");
    let gaps: Vec<u32> = (first..=last).filter(|&x| !has(x)).collect();
    assert!(gaps.is_empty(), "the curve is hidden at columns {gaps:?}");
}

/// Several reference lines get different dashes and greys, so their legend entries differ.
#[test]
fn reference_lines_look_different() {
    let plot = LinePlot {
        hlines: vec![(0.1, "a".into()), (0.25, "b".into()), (0.5, "c".into())],
        ..LinePlot::default()
    };
    let samples: Vec<(i32, i32, u8)> = plot
        .legend_entries()
        .iter()
        .map(|(_, s)| match *s {
            Sample::Dashed(d, g, c) => (d, g, c.0),
            _ => panic!("not a dashed sample"),
        })
        .collect();
    assert_eq!(samples.len(), 3);
    for (i, a) in samples.iter().enumerate() {
        for b in &samples[i + 1..] {
            assert_ne!(a, b);
        }
    }
}

#[test]
fn stacking_and_upscaling_keep_values() {
    let a = Image::from_vec(2, 1, vec![1.0, 2.0]).unwrap();
    let b = Image::from_vec(1, 2, vec![3.0, 4.0]).unwrap();
    let s = hstack(&[&a, &b], 1, 0.0);
    assert_eq!((s.width(), s.height()), (4, 2));
    assert_eq!(s.data(), vec![1.0, 2.0, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0]);
    let u = upscale(&a, 3);
    assert_eq!((u.width(), u.height()), (6, 3));
    assert_eq!(u.get(5, 2), Some(2.0));
}
