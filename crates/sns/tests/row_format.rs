//! `sns::io::write_row` (ryu) prints the shortest digits that round-trip:
//! every value parses back to the same bits. The digits are `{:?}`'s; only
//! the notation differs at exponent -5 (ryu `0.00001`, `{:?}` `1e-5`).

#[test]
fn rows_keep_the_debug_digits_and_round_trip() {
    let mut values = vec![
        0.0,
        -0.0,
        1.0,
        -1.5,
        0.1,
        1e-7,
        1e-5,
        1e-4,
        0.0001234,
        1e15,
        1e16,
        1.5e16,
        123456.789,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        f64::EPSILON,
        -20.000000000000004,
    ];
    let mut x = 0.7_f64;
    for _ in 0..2000 {
        x = (x * 3.9 * (1.0 - x)).abs(); // logistic map: arbitrary mantissas
        values.push(x * 10f64.powi((x * 40.0) as i32 - 20));
    }
    let mut out = Vec::new();
    sns::io::write_row(&mut out, 7, &values).unwrap();
    let debug: String = values.iter().map(|v| format!(",{v:?}")).collect();
    assert_ne!(
        String::from_utf8(out.clone()).unwrap(),
        format!("7{debug}\n")
    );
    let digits = |s: &str| -> usize { s.bytes().filter(u8::is_ascii_digit).count() };
    for (a, v) in String::from_utf8(out.clone())
        .unwrap()
        .split(',')
        .skip(1)
        .zip(&values)
    {
        // no longer than `{:?}` bar the zeros of `0.0000x` (at most 5 more)
        assert!(digits(a) <= digits(&format!("{v:?}")) + 5, "{a} vs {v:?}");
    }
    let text = String::from_utf8(out).unwrap();
    let parsed: Vec<f64> = text
        .trim_end()
        .split(',')
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    for (a, b) in values.iter().zip(&parsed) {
        assert_eq!(a.to_bits(), b.to_bits(), "{a:?}");
    }
    let mut nf = Vec::new();
    sns::io::write_row(&mut nf, 1, &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY]).unwrap();
    assert_eq!(nf, b"1,NaN,inf,-inf\n");
}
