//! Samples the user already has (SampleTable) and option names.

use tp_core::hull::HullKind;
use tp_core::names::OptionName;
use tp_core::{CoreError, Domain, FnModel, Grid, HosvdSettings, MaskSource, QlpvModel, SampleTable, hosvd};

fn grid() -> Grid {
    Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 2.0)]).unwrap(), &[9, 7]).unwrap()
}

fn model() -> FnModel<'static> {
    FnModel::new(2, 2, 1, |p, out| out.copy_from_slice(&[p[0] * p[1] + 1.0, (p[0] * 1.3).sin() * p[1].exp()]))
}

/// The samples in C order over (i₁, i₂, row, col), as numpy would hold them.
fn samples(g: &Grid, m: &impl QlpvModel) -> Vec<f64> {
    let mut data = Vec::new();
    let mut out = vec![0.0; 2];
    for &x in g.axis(0).points() {
        for &y in g.axis(1).points() {
            m.eval(&[x, y], &mut out).unwrap();
            data.extend_from_slice(&out);
        }
    }
    data
}

#[test]
fn a_sample_table_transforms_like_the_model_it_was_sampled_from() {
    let g = grid();
    let m = model();
    let table = SampleTable::new(g.clone(), (2, 1), samples(&g, &m)).unwrap();
    let s = HosvdSettings { mask: MaskSource::None, ..Default::default() };
    let a = hosvd(&m, &g, &s).unwrap();
    let b = hosvd(&table, &g, &s).unwrap();
    assert_eq!(a.ranks(), b.ranks());
    for (x, y) in a.singular_values().iter().flatten().zip(b.singular_values().iter().flatten()) {
        assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{x} vs {y}");
    }
}

#[test]
fn a_sample_table_refuses_bad_data_and_points_off_its_grid() {
    let g = grid();
    let mut data = samples(&g, &model());
    assert!(matches!(SampleTable::new(g.clone(), (2, 1), data[1..].to_vec()), Err(CoreError::Shape { .. })));
    data[2 * (3 * 7 + 4) + 1] = f64::NAN;
    match SampleTable::new(g.clone(), (2, 1), data) {
        Err(CoreError::NonFiniteSample { point, row: 1, col: 0, .. }) => {
            assert_eq!(point, vec![g.axis(0).points()[3], g.axis(1).points()[4]]);
        }
        other => panic!("expected NonFiniteSample, got {other:?}"),
    }
    let table = SampleTable::new(g.clone(), (2, 1), samples(&g, &model())).unwrap();
    let mut out = [0.0; 2];
    let e = table.eval(&[0.1234, 0.0], &mut out).unwrap_err();
    assert!(e.to_string().contains("not a grid point"), "{e}");
    table.eval(&[g.axis(0).points()[2], 2.0], &mut out).unwrap();
}

#[test]
fn every_option_name_parses_back_to_its_value_and_unknown_names_list_the_valid_ones() {
    for &name in HullKind::NAMES {
        let k = HullKind::from_name(name).unwrap();
        assert_eq!(k.name(), name);
        assert_eq!(name.to_uppercase().parse::<HullKind>().unwrap(), k, "case is ignored for hull kinds");
    }
    assert_eq!("rno".parse::<HullKind>().unwrap(), HullKind::Irno);
    for &name in MaskSource::NAMES {
        assert_eq!(MaskSource::from_name(name).unwrap().name(), name);
    }
    let e = "cone".parse::<HullKind>().unwrap_err();
    assert_eq!(e.valid, HullKind::NAMES);
    for v in HullKind::NAMES {
        assert!(e.to_string().contains(v), "{e}");
    }
    assert!("Auto".parse::<MaskSource>().is_err(), "option names are exact");
}
