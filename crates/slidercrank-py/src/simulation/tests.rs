use super::*;

#[test]
fn rows_flatten_row_major() {
    assert_eq!(
        rows4(&[[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]], |r| *r),
        vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
    );
}
