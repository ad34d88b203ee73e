use super::*;

#[test]
fn model_errors_name_their_argument() {
    let e = ModelError::NotPositive("m2");
    assert!(e.to_string().starts_with("m2 "), "{e}");
    let e = ModelError::OutOfStroke;
    assert!(e.to_string().starts_with("a "), "{e}");
    let e = Error::value("dt", "must be positive");
    assert!(matches!(e, Error::Value(ref s) if s == "dt must be positive"));
}
