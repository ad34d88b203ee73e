use super::*;

#[test]
fn shapes_print_like_numpy() {
    assert_eq!(shape_str(&[]), "()");
    assert_eq!(shape_str(&[4]), "(4,)");
    assert_eq!(shape_str(&[2, 3]), "(2, 3)");
}

#[test]
fn scalar_checks_name_the_argument() {
    assert!(finite("dt", 1.0).is_ok());
    match positive("dt", 0.0) {
        Err(Error::Value(m)) => assert!(m.starts_with("dt must be positive"), "{m}"),
        other => panic!("unexpected {other:?}"),
    }
    match finite("theta1", f64::NAN) {
        Err(Error::Value(m)) => assert!(m.starts_with("theta1 must be finite"), "{m}"),
        other => panic!("unexpected {other:?}"),
    }
}
