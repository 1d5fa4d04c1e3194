//! The reader's tests: every path against the plain one, errors with their line and column.

use super::*;

/// The options of a parsing test: times in seconds and no physics check (the tests'
/// rows are small made-up numbers; the time unit rule and the checks have tests of their own).
fn lenient(o: &ReadOptions) -> ReadOptions {
    ReadOptions { time_unit: o.time_unit.or(Some(1.0)), skip_plausibility: true, ..o.clone() }
}

fn read(text: &str, o: &ReadOptions) -> Result<Recording, ReadError> {
    read_recording_from(text.as_bytes(), "mem.csv", &lenient(o))
}

/// The fast reader gives what the plain one gives: the same recording or the same error.
fn same_on_both_paths(text: &str, o: &ReadOptions, what: &str) {
    let o = &lenient(o);
    let fast = read_recording_from_engine(text.as_bytes(), "m", o, &Engine::default());
    let slow = read_recording_from_engine(text.as_bytes(), "m", o, &Engine::reference());
    assert_eq!(format!("{fast:?}"), format!("{slow:?}"), "{what}");
}

#[test]
fn printed_times_are_kept_as_ticks_and_others_as_seconds_bit_for_bit() {
    let parsed = |text: &str| -> Vec<u64> {
        text.lines().map(|l| l.split(',').next().unwrap().parse::<f64>().unwrap().to_bits()).collect()
    };
    // Five decimals, unevenly spaced (as a device's clock is): ticks of 10 µs.
    let printed: String = (0..5000).map(|i| format!("{:.5},0.1,0.2,9.8\n", i as f64 * 0.00997)).collect();
    // Full precision: no decimal tick holds a third.
    let full: String = (0..500).map(|i| format!("{},0.1,0.2,9.8\n", i as f64 / 3.0)).collect();
    // Ticks from the first row on, from the 1000th (the column so far stored then), or
    // never (a short line stays f64).
    let small_blocks = Engine { block_bytes: 2 * MAX_LINE_BYTES + 2, ..Engine::default() };
    let engines = [
        (Engine { ticks_from_rows: 1, ..Engine::default() }, true),
        (Engine { ticks_from_rows: 1, ..Engine::reference() }, true),
        (Engine { ticks_from_rows: 1000, ..small_blocks }, true),
        (Engine::default(), false),
    ];
    for (rows, tick) in [(printed, Some(1e-5)), (full, None)] {
        for (engine, ticking) in &engines {
            let r = read_recording_from_engine(
                format!("t,ax,ay,az\n{rows}").as_bytes(),
                "t.csv",
                &lenient(&Default::default()),
                engine,
            )
            .unwrap();
            assert_eq!(r.times.tick_s(), tick.filter(|_| *ticking), "{engine:?}");
            assert_eq!(r.times.iter().map(f64::to_bits).collect::<Vec<_>>(), parsed(&rows), "{engine:?}");
        }
    }
}

#[test]
fn time_figures_of_two_runs_join_as_one() {
    let ts = [0.0, 0.1, 0.1, 0.2, 0.15, 0.3, 0.3, 0.3, 0.25, 0.4];
    let whole = {
        let mut w = TimeStats::default();
        w.add(ts);
        w
    };
    assert_eq!(whole.backwards, Some((3, 0.2, 0.15)));
    for a in 0..=ts.len() {
        for b in a..=ts.len() {
            let part = |r: &[f64]| {
                let mut p = TimeStats::default();
                p.add(r.iter().copied());
                p
            };
            let joined = part(&ts[..a]).then(part(&ts[a..b])).then(part(&ts[b..]));
            assert_eq!(format!("{joined:?}"), format!("{whole:?}"), "cut at {a} and {b}");
        }
    }
}

#[test]
fn a_time_line_that_changes_on_the_way_reads_as_on_the_plain_path() {
    // Blocks of about 3000 rows, the later ones parsed straight into ticks: a time
    // line that turns finer, turns into seconds, steps back or repeats in a later block.
    let rows =
        |f: &dyn Fn(usize) -> String| -> String { (0..20_000).map(|i| format!("{},0.1,0.2,9.8\n", f(i))).collect() };
    let texts = [
        rows(&|i| if i < 9000 { format!("{:.3}", i as f64 * 0.01) } else { format!("{:.5}", i as f64 * 0.01001) }),
        rows(&|i| if i < 12_000 { format!("{:.2}", i as f64 * 0.01) } else { format!("{}", i as f64 / 3.0) }),
        rows(&|i| format!("{:.2}", if i == 15_000 { 1.0 } else { i as f64 * 0.01 })),
        rows(&|i| format!("{:.2}", if i == 14_000 { 139.99 } else { i as f64 * 0.01 })),
    ];
    let engines = [
        Engine { ticks_from_rows: 1, block_bytes: 2 * MAX_LINE_BYTES + 2, ..Engine::default() },
        Engine {
            ticks_from_rows: 1,
            threads: 2,
            parallel_min_bytes: 1,
            block_bytes: 2 * MAX_LINE_BYTES + 2,
            ..Engine::default()
        },
    ];
    for text in texts {
        let text = format!("t,ax,ay,az\n{text}");
        let want =
            read_recording_from_engine(text.as_bytes(), "t.csv", &lenient(&Default::default()), &Engine::reference());
        for engine in &engines {
            let got = read_recording_from_engine(text.as_bytes(), "t.csv", &lenient(&Default::default()), engine);
            assert_eq!(format!("{got:?}"), format!("{want:?}"), "{engine:?}");
        }
    }
}

#[test]
fn header_names_are_recognised() {
    assert_eq!(role_of(b"Acc_X"), Role::Acc(0));
    assert_eq!(role_of(b"accel_y"), Role::Acc(1));
    assert_eq!(role_of(b"az"), Role::Acc(2));
    // A time name with no unit leaves the unit to be told from the values.
    assert_eq!(role_of(b"timestamp"), Role::Time(None));
    assert_eq!(role_of(b"time_ms"), Role::Time(Some(1e-3)));
    assert_eq!(role_of(b"t"), Role::Time(None));
    assert_eq!(role_of(b"time_s"), Role::Time(Some(1.0)));
    assert_eq!(role_of(b"gyr_x"), Role::Gyro(0));
    assert_eq!(role_of(b"Gyr_Y"), Role::Gyro(1));
    assert_eq!(role_of(b"gz"), Role::Gyro(2));
    assert_eq!(role_of(b"omega_x"), Role::Gyro(0));
    assert_eq!(role_of(b"wy"), Role::Gyro(1));
    assert_eq!(role_of(b"rot_z"), Role::Gyro(2));
    assert_eq!(role_of(b"temp"), Role::Temp);
    assert_eq!(role_of(b"n_samples"), Role::Counter);
    assert_eq!(role_of(b"a1"), Role::Other);
}

#[test]
fn names_and_units_of_the_common_layouts_are_read() {
    // EuRoC / TUM-VI, Kalibr.
    assert_eq!(role_of(b"#timestamp [ns]"), Role::Time(Some(1e-9)));
    assert_eq!(role_of(b"w_RS_S_x [rad s^-1]"), Role::Gyro(0));
    assert_eq!(role_of(b"a_RS_S_z [m s^-2]"), Role::Acc(2));
    assert_eq!(role_of(b"alpha_y"), Role::Acc(1));
    // PX4 ulog CSV, ArduPilot.
    assert_eq!(role_of(b"gyro_rad[1]"), Role::Gyro(1));
    assert_eq!(role_of(b"accelerometer_m_s2[2]"), Role::Acc(2));
    assert_eq!(role_of(b"accelerometer_timestamp_relative"), Role::Other);
    assert_eq!(role_of(b"TimeUS"), Role::Time(Some(1e-6)));
    assert_eq!(role_of(b"GyrX"), Role::Gyro(0));
    assert_eq!(role_of(b"AccZ"), Role::Acc(2));
    // rostopic echo -p.
    assert_eq!(role_of(b"%time"), Role::Time(Some(1e-9)));
    assert_eq!(role_of(b"field.header.stamp"), Role::Time(Some(1e-9)));
    assert_eq!(role_of(b"field.header.seq"), Role::Counter);
    assert_eq!(role_of(b"field.angular_velocity.x"), Role::Gyro(0));
    assert_eq!(role_of(b"field.linear_acceleration.z"), Role::Acc(2));
    assert_eq!(role_of(b"field.orientation.x"), Role::Other);
    // x-io, units in parentheses; a magnetometer is never a sensor of interest.
    assert_eq!(role_of(b"Time (s)"), Role::Time(Some(1.0)));
    assert_eq!(role_of(b"Gyroscope X (deg/s)"), Role::Gyro(0));
    assert_eq!(role_of(b"Magnetometer Z (uT)"), Role::Mag(2));
    assert_eq!(role_of(b"mag_y"), Role::Mag(1));
    // Units written every way.
    let unit = |n: &[u8]| name_parts(n).unit;
    assert_eq!(unit(b"t (ms)").as_deref().and_then(time_unit_factor), Some(1e-3));
    assert_eq!(unit(b"time_us").as_deref().and_then(time_unit_factor), Some(1e-6));
    assert_eq!(unit(b"ax_mps2").as_deref().and_then(acc_unit_of), Some(Units::Mps2));
    assert_eq!(unit(b"acc_x [m/s^2]").as_deref().and_then(acc_unit_of), Some(Units::Mps2));
    assert_eq!(unit(b"ax (g)").as_deref().and_then(acc_unit_of), Some(Units::G));
    assert_eq!(unit(b"gx [rad/s]").as_deref().and_then(gyro_unit_of), Some(GyroUnits::Rad));
    assert_eq!(unit(b"gyro_x_dps").as_deref().and_then(gyro_unit_of), Some(GyroUnits::Deg));
    assert_eq!(unit(b"gyro_z (deg/s)").as_deref().and_then(gyro_unit_of), Some(GyroUnits::Deg));
    assert_eq!(unit("mx [µT]".as_bytes()).as_deref(), Some("µT"));
}

#[test]
fn csv_with_header_time_and_comments() {
    let r = read("# made by hand\ntime,acc_x,acc_y,acc_z\n0.0,1,2,3\n0.5,4,5,6\n1.0,7,8,9\n", &ReadOptions::default())
        .unwrap();
    assert_eq!(r.acc, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]);
    assert!((r.rate_hz - 2.0).abs() < 1e-12);
    assert!(r.gyro.is_none());
}

#[test]
fn six_axis_header_gives_gyro_and_temperature() {
    let r = read("t,ax,ay,az,gx,gy,gz,temp\n0,1,2,3,0.1,0.2,0.3,25.5\n1,4,5,6,0.4,0.5,0.6,25.6\n", &Default::default())
        .unwrap();
    assert_eq!(r.gyro, Some(vec![[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]));
    assert_eq!(r.temp_c, Some(vec![25.5, 25.6]));
    let o = ReadOptions { no_gyro: true, ..Default::default() };
    assert!(read("t,ax,ay,az,gx,gy,gz\n0,1,2,3,4,5,6\n1,1,2,3,4,5,6\n", &o).unwrap().gyro.is_none());
}

#[test]
fn whitespace_without_header_is_t_x_y_z() {
    let r = read("  0.01   1.0e+01  2  3\n 0.02  4 5 6\n", &ReadOptions::default()).unwrap();
    assert_eq!(r.acc[0], [10.0, 2.0, 3.0]);
    assert!((r.rate_hz - 100.0).abs() < 1e-9);
}

#[test]
fn metadata_lines_before_header_give_the_rate() {
    let r =
        read("Fs,100\nLogging Type,0\nax,ay,az,gx,gy,gz\n1,2,3,0,0,0\n4,5,6,0,0,0\n", &ReadOptions::default()).unwrap();
    assert_eq!(r.rate_hz, 100.0);
    assert_eq!(r.acc.len(), 2);
    assert_eq!(r.gyro.as_ref().map(Vec::len), Some(2));
}

#[test]
fn bad_number_names_line_and_column() {
    let e = read("t,ax,ay,az\n0,1,2,3\n1,1,x7,3\n", &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.starts_with("mem.csv:3:5:"), "{e}");
    assert!(e.contains("'x7'"), "{e}");
}

#[test]
fn skip_bad_lines_counts_them() {
    let o = ReadOptions { skip_bad_lines: true, ..Default::default() };
    let r = read("t,ax,ay,az\n0,1,2,3\n1,nan,2,3\n2,1,2\n3,1,2,3\n", &o).unwrap();
    assert_eq!(r.acc.len(), 2);
    assert!(r.notices.iter().any(|n| n.contains("skipped 2 bad line")), "{:?}", r.notices);
}

#[test]
fn an_empty_tab_separated_field_is_never_read_as_the_next_one() {
    let o = ReadOptions { rate_hz: Some(10.0), skip_bad_lines: true, ..Default::default() };
    // z is empty on the second row; the next column's 4 must not become z.
    let r = read("t\tax\tay\taz\tother\n0\t1\t2\t3\t9\n1\t1\t2\t\t4\n2\t1\t2\t3\t9\n", &o).unwrap();
    assert_eq!(r.acc, vec![[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]);
    let r = read("t\tax\tay\taz\n0\t1\t2\t3\n1\t1\t\t3\n", &o).unwrap();
    assert_eq!(r.acc.len(), 1);
    // Spaces around tab-separated numbers are still padding.
    let r = read("t\tax\tay\taz\n0\t 1 \t2\t3\n", &o).unwrap();
    assert_eq!(r.acc, vec![[1.0, 2.0, 3.0]]);
}

#[test]
fn empty_fields_keep_their_columns() {
    let o = ReadOptions { acc_cols: Some([1, 2, 3]), rate_hz: Some(10.0), ..Default::default() };
    let r = read("7,1,2,3\n,4,5,6\n", &o).unwrap();
    assert_eq!(r.acc[1], [4.0, 5.0, 6.0]);
}

#[test]
fn semicolons_with_decimal_commas() {
    let r = read("t;ax;ay;az\n0,00;9,81;0,5;-0,25\n0,01;9,80;0,4;-0,3\n", &Default::default()).unwrap();
    assert_eq!(r.acc[0], [9.81, 0.5, -0.25]);
    assert!((r.rate_hz - 100.0).abs() < 1e-9);
    // Without a header too.
    let r = read("0,00;9,81;0,5;-0,25\n0,01;9,80;0,4;-0,3\n", &Default::default()).unwrap();
    assert_eq!(r.acc[1], [9.80, 0.4, -0.3]);
}

#[test]
fn unknown_axis_names_are_chosen_by_position_and_said() {
    let r = read("time,temp,a1,a2,a3\n0,25,1,2,9\n1,25,1,2,9.1\n", &Default::default()).unwrap();
    assert_eq!(r.acc[0], [1.0, 2.0, 9.0]);
    assert_eq!(r.temp_c, Some(vec![25.0, 25.0]));
    let said = r.notices.first().cloned().unwrap_or_default();
    assert!(said.contains("x = 'a1' (column 2)") && said.contains("time = 'time'"), "{said}");
}

#[test]
fn explicit_acc_columns_keep_the_time_column() {
    let o = ReadOptions { acc_cols: Some([2, 3, 4]), ..Default::default() };
    let r = read("time,temp,a1,a2,a3\n0,25,1,2,9\n0.5,25,1,2,9.1\n", &o).unwrap();
    assert_eq!(r.acc[1], [1.0, 2.0, 9.1]);
    assert!((r.rate_hz - 2.0).abs() < 1e-12, "{}", r.rate_hz);
}

#[test]
fn the_fast_path_agrees_with_the_plain_one_on_odd_rows() {
    let text = "t,ax,ay,az\n0,1,2,3\n0.1,\"4\",5 , 6\r\n0.2, +7,8e0,.9\n0.3,1.,2,3\n# note\n\n0.4,1,2,3,extra\n";
    let fast =
        read_recording_from_engine(text.as_bytes(), "m", &lenient(&Default::default()), &Engine::default()).unwrap();
    let slow =
        read_recording_from_engine(text.as_bytes(), "m", &lenient(&Default::default()), &Engine::reference()).unwrap();
    assert_eq!(fast, slow);
    assert_eq!(fast.acc[1], [4.0, 5.0, 6.0]);
    assert_eq!(fast.acc[2], [7.0, 8.0, 0.9]);
}

#[test]
fn rows_that_find_their_own_end_read_as_on_the_plain_path() {
    // Each text starts with rows the line-free path takes, then a row that tests where
    // it must stop: at the newline, never in the next line.
    let good = "0,1,2,3\n0.01,1.5,-2.5,3.25\n";
    let tails = [
        "0.02,1,2,3\r\n0.03,1,2,3\r\r\n",
        "0.02,1,2,3 \t\n0.03,1,2, 3\n",
        "0.02,1,2,3,4,5\n0.03,1,2,3,\n",
        "0.02,1,2\n3,4,5,6\n",
        "0.02,1,2,\n3,4,5,6\n",
        "0.02,1,2,3",
        "0.02,1,2,3,",
        "0.02,1,2,3\n\n# c\n0.03,4,5,6\n",
        "0.02,1,2,3x\n0.03,1,2,3\n",
        "0.02,1,2,inf\n0.03,1,2,1e999\n",
        "0.02,1,2,3\r0.03\n",
    ];
    let ws_good = "0 1 2 3\n 0.01  1.5e0 -2.5 3.25\n";
    let ws_tails = [
        "0.02 1 2\n3 4 5 6\n",
        "0.02 1 2 3 4\n",
        "0.02 1 2 3  \r\n0.03\t1 2 3\n",
        "0.02 1 2 3",
        "0.02 1 2\r\n3 4 5 6\n",
    ];
    // Full-precision rows first: the fields are then tracked as long.
    let long = "0,0.06581494042221533,-0.18694549706722904,9.8524134944936\n0.01,1.5,-2.5,3.25\n";
    let texts = tails
        .iter()
        .flat_map(|t| [format!("t,ax,ay,az\n{good}{t}"), format!("t,ax,ay,az\n{long}{t}")])
        .chain(ws_tails.iter().map(|t| format!("{ws_good}{t}")));
    for text in texts {
        for skip in [false, true] {
            let o = ReadOptions { skip_bad_lines: skip, ..Default::default() };
            same_on_both_paths(&text, &o, &format!("{text:?} (skip {skip})"));
        }
    }
}

#[test]
fn decimals_that_change_from_row_to_row_read_as_on_the_plain_path() {
    // A field's decimals are read as a word of the last row's count: rows with more,
    // fewer, none, eight or more, an exponent right after them, a point after them.
    let fields = [
        "0.125",
        "0.25",
        "0.1255",
        "0.12551",
        "3.1250000",
        "3.12500001",
        "2.5e1",
        "2.55e-1",
        "7",
        "7.",
        "1.5.5",
        "0.1234567",
        "-0.1234567",
        "+0.12345678",
        "0.1234567e2",
        "0.12x",
        "0.123 ",
    ];
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    use rand::{Rng, SeedableRng};
    for delim in [",", " "] {
        let mut text = String::from(if delim == "," { "t,ax,ay,az\n" } else { "" });
        for i in 0..3000 {
            let f: Vec<&str> = (0..3).map(|_| fields[rng.random_range(0..fields.len())]).collect();
            text.push_str(&format!("{}.{:03}{delim}{}\n", i / 1000, i % 1000, f.join(delim)));
        }
        for text in [text.clone(), text.trim_end().to_string()] {
            let o = ReadOptions { skip_bad_lines: true, ..Default::default() };
            same_on_both_paths(&text, &o, &format!("delimiter {delim:?}"));
        }
    }
}

#[test]
fn long_and_short_fields_in_turn_read_as_on_the_plain_path() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    // A chunk whose first row has full-precision fields reads a field after a long one
    // straight with fast-float2: every kind of field must still read as the plain path
    // reads it.
    let odd = ["+7", "1.", ".5", "+.5", "-0", "1e5", "1.e5", "2.5e-3", " 3.25 ", "1e", "inf", "0x1", "1.5.2", ""];
    for delim in [",", " ", "\t", ";"] {
        let mut text = format!(
            "t{delim}ax{delim}ay{delim}az\n0{delim}0.06581494042221533{delim}-0.18694549706722904{delim}9.8524134944936\n"
        );
        for i in 1..400 {
            let fields: Vec<String> = (0..3)
                .map(|_| match rng.random_range(0..3) {
                    0 => format!("{}", rng.random_range(-20.0..20.0f64)),
                    1 => format!("{:.4}", rng.random_range(-20.0..20.0f64)),
                    _ => odd[rng.random_range(0..odd.len())].to_string(),
                })
                .map(|f| if delim == ";" { f.replace('.', ",") } else { f })
                .filter(|f| !(f.trim().is_empty() && delim == " "))
                .collect();
            text.push_str(&format!("{i}{delim}{}\n", fields.join(delim)));
        }
        let o = ReadOptions { skip_bad_lines: true, ..Default::default() };
        let o = lenient(&o);
        let fast = read_recording_from_engine(text.as_bytes(), "m", &o, &Engine::default()).unwrap();
        let slow = read_recording_from_engine(text.as_bytes(), "m", &o, &Engine::reference()).unwrap();
        assert_eq!(fast, slow, "delimiter {delim:?}");
        assert!(fast.len() > 50, "{}", fast.len());
    }
}

#[test]
fn binary_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.bag");
    std::fs::write(&p, b"#ROSBAG V2.0\n\0\0\0").unwrap();
    let e = read_recording(&p, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("ROS 1 bag") && e.contains("cut short"), "{e}");
    std::fs::write(&p, b"#ROSBAG V1.2\n").unwrap();
    let e = read_recording(&p, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("not ROS bag format 2.0"), "{e}");
    std::fs::write(&p, b"PK\x03\x04zip").unwrap();
    let e = read_recording(&p, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("zip archive"), "{e}");
}

#[test]
fn gzip_is_read_through() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.csv.gz");
    let mut z = flate2::write::GzEncoder::new(std::fs::File::create(&p).unwrap(), flate2::Compression::fast());
    z.write_all(b"t,ax,ay,az\n0,1,2,3\n1,4,5,6\n").unwrap();
    z.finish().unwrap();
    let r = read_recording(&p, &lenient(&Default::default())).unwrap();
    assert_eq!(r.acc, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    assert!(r.notices[0].contains("gzip"), "{:?}", r.notices);
}

/// The fuzzer's finding (`fuzz/findings/`): a file whose last line is its header, with no
/// newline after it, ran the reader one byte past its buffer. It is a file with no data.
#[test]
fn a_last_header_line_without_its_newline_is_no_data_not_a_panic() {
    for text in ["t,ax,ay,az", "# comment\nt,ax,ay,az", "t,ax,ay,az\r"] {
        let e = read_recording_from(text.as_bytes(), "h.csv", &ReadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("a header but no data rows"), "{text:?}: {e}");
        same_on_both_paths(text, &ReadOptions::default(), text);
    }
    let found = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/findings/text-header-at-eof-past-the-buffer"))
        .expect("the finding");
    assert!(read_recording_from(&*found, "found.csv", &ReadOptions::default()).is_err());
}
