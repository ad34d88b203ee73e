//! The firmware's computation on the host: prints the same lines as `closed-loop` does under
//! QEMU, so that `check.sh` can compare them byte for byte.
fn main() {
    slidercrank_firmware::report(|line| println!("{line}"));
}
