//! Engine benchmarks: text parsing throughput, the 30-pose fit, and the Xsens recording end to end.
//!
//! `cargo bench --bench engine`; the one-hour recording figure comes from `scripts/bench.sh`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use plumb::calib::fit::{FitOptions, fit};
use plumb::calib::gravity::STANDARD_GRAVITY_MPS2;
use plumb::calib::gyro::GyroBiasMode;
use plumb::calib::pipeline::{CalibrateOptions, calibrate_recording, calibrate_recording_gyro};
use plumb::calib::plan::targets;
use plumb::calib::recording::Units;
use plumb::calib::simulate::{SimConfig, pose_means, random_truth};
use plumb::io::text::{Engine, ReadOptions, read_recording, read_recording_from_engine};
use rand::SeedableRng;

fn xsens() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat")
}

fn benches(c: &mut Criterion) {
    // Parsing: a CSV of simulated samples held in memory (no disk in the loop).
    let rec = plumb::calib::simulate::simulate_session(SimConfig::default(), random_truth(1), Default::default(), None);
    // Eight sessions one after the other, the time going on (a time line that stepped
    // back would be read to the end and then refused).
    let mut text = String::from("t,ax,ay,az\n");
    let span = rec.times.last().unwrap_or(0.0) + 0.01;
    for k in 0..8 {
        for (t, a) in rec.times.iter().zip(&rec.acc) {
            let t = t + k as f64 * span;
            text.push_str(&format!("{t:.5},{:.6},{:.6},{:.6}\n", a[0], a[1], a[2]));
        }
    }
    let bytes = text.into_bytes();
    let xsens_bytes = std::fs::read(xsens()).unwrap_or_default();
    let mut g = c.benchmark_group("parse");
    let one = Engine { threads: 1, ..Engine::default() };
    let both = Engine::default();
    let mps2 = ReadOptions { units: Some(Units::Mps2), ..Default::default() };
    let raw = ReadOptions { units: Some(Units::Raw), ..Default::default() };
    for (name, engine) in [("one_core", one), ("all_cores", both), ("plain_reference", Engine::reference())] {
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(format!("csv_t_ax_ay_az/{name}"), |b| {
            b.iter(|| read_recording_from_engine(black_box(&bytes[..]), "bench.csv", &mps2, &engine).unwrap().len())
        });
        g.throughput(Throughput::Bytes(xsens_bytes.len() as u64));
        g.bench_function(format!("xsens_whitespace/{name}"), |b| {
            b.iter(|| read_recording_from_engine(black_box(&xsens_bytes[..]), "xsens", &raw, &engine).unwrap().len())
        });
    }
    g.finish();

    // The live line protocol: lines per second through the parser, one core.
    let lines: Vec<u8> = (0..100_000)
        .flat_map(|i| {
            format!("{:.3},{:.5},{:.5},{:.5}\n", i as f64 * 0.001, 0.1234 + i as f64 * 1e-6, -0.5678, 9.80665)
                .into_bytes()
        })
        .collect();
    let mut g = c.benchmark_group("line_protocol");
    g.throughput(Throughput::Elements(100_000));
    g.bench_function("t_ax_ay_az_100k_lines", |b| {
        b.iter(|| {
            let mut p = plumb::source::line::LineParser::new(Default::default());
            let mut out = Vec::with_capacity(100_000);
            for chunk in lines.chunks(4096) {
                p.feed(black_box(chunk), &mut out);
            }
            out.len()
        })
    });
    g.finish();

    let truth = random_truth(2);
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let means =
        pose_means(&truth, &targets(30), STANDARD_GRAVITY_MPS2, SimConfig::default().noise_sigma_mps2(), 200, &mut rng);
    c.bench_function("fit_30_poses", |b| {
        b.iter(|| fit(black_box(&means), STANDARD_GRAVITY_MPS2, &FitOptions::default()).map(|o| o.solve.cost))
    });

    // The vector estimator on the same 30 poses with their listed directions (the mount at
    // the identity, the start from the data), and the whole known-orientation fit (the norm
    // fit, the match, the vector fit).
    let ups = targets(30);
    let start = plumb::calib::fit::initial_guess(&means, STANDARD_GRAVITY_MPS2).unwrap();
    c.bench_function("vector_fit_30_poses", |b| {
        b.iter(|| {
            plumb::calib::vector::fit_vector(black_box(&means), &ups, STANDARD_GRAVITY_MPS2, &start)
                .map(|v| v.solve.cost)
        })
    });
    let known = plumb::calib::known::KnownOptions {
        list: plumb::calib::orientations::PoseList::built_in("robot30").unwrap(),
        how: plumb::calib::orientations::Match::Order,
        estimator: plumb::calib::known::Estimator::Both,
        residual: Default::default(),
    };
    c.bench_function("known_fit_30_poses_norm_and_vector", |b| {
        b.iter(|| {
            plumb::calib::known::fit_known(black_box(&means), STANDARD_GRAVITY_MPS2, &known).map(|v| v.0.solve.cost)
        })
    });

    // The Xsens pair: each stage alone, then both triads end to end.
    let raw = ReadOptions { units: Some(Units::Raw), ..Default::default() };
    let gyro_path = xsens().with_file_name("xsens_gyro.mat");
    let mut pair = read_recording(&xsens(), &raw).unwrap();
    let gyro = read_recording(&gyro_path, &raw).unwrap();
    plumb::io::text::attach_gyro(&mut pair, gyro, "xsens_gyro.mat", None).unwrap();
    let acc_cal = calibrate_recording(&pair, 9.81744, &CalibrateOptions::default(), &|_| {}).unwrap();
    c.bench_function("xsens_read_acc", |b| b.iter(|| read_recording(&xsens(), &raw).map(|r| r.len())));
    c.bench_function("xsens_acc_sweep", |b| {
        b.iter(|| calibrate_recording(&pair, 9.81744, &CalibrateOptions::default(), &|_| {}).map(|c| c.fit.solve.cost))
    });
    let mut known = pair.clone();
    known.gyro_units = Some(plumb::calib::recording::GyroUnits::Raw);
    c.bench_function("xsens_gyro_fit_units_guessed", |b| {
        b.iter(|| {
            calibrate_recording_gyro(&pair, &acc_cal, GyroBiasMode::Auto, 30.0, None).map(|g| g.map(|g| g.solve.cost))
        })
    });
    c.bench_function("xsens_gyro_fit", |b| {
        b.iter(|| {
            calibrate_recording_gyro(&known, &acc_cal, GyroBiasMode::Auto, 30.0, None).map(|g| g.map(|g| g.solve.cost))
        })
    });
    // The same on one of the pool's threads, as `plumb calibrate` and the worker run it.
    c.bench_function("xsens_gyro_fit_in_pool", |b| {
        b.iter(|| {
            rayon::scope(|_| {
                calibrate_recording_gyro(&known, &acc_cal, GyroBiasMode::Auto, 30.0, None)
                    .map(|g| g.map(|g| g.solve.cost))
            })
        })
    });

    // XBus: 100 000 MTData2 frames as an MTi sends them (counter, time, acceleration, rate
    // of turn, temperature, status; 61 bytes each) fed in 4 KiB reads, each decoded to a
    // sample on the time line.
    let frames: Vec<u8> = (0..100_000u32)
        .flat_map(|k| {
            let m = plumb::source::xbus::Mtdata2 {
                packet_counter: Some(k as u16),
                sample_time_fine: Some(k * 25),
                acc: Some([0.1, -0.2, 9.8]),
                gyro: Some([0.01, 0.02, -0.03]),
                temp_c: Some(31.5),
                status: Some(3),
                ..Default::default()
            };
            plumb::source::xbus::frame(0x36, &m.payload())
        })
        .collect();
    let mut g = c.benchmark_group("xbus");
    g.throughput(Throughput::Elements(100_000));
    g.bench_function("decode_100k_mtdata2_frames", |b| {
        b.iter(|| {
            let mut session = plumb::source::xsens::XsensSession::new(Default::default());
            let mut decoder = plumb::source::xbus::Decoder::new();
            let mut n = 0usize;
            for chunk in frames.chunks(4096) {
                decoder.feed(chunk, |f| {
                    if let Ok(m) = plumb::source::xbus::Mtdata2::parse(f.data)
                        && session.sample(&m).is_some()
                    {
                        n += 1;
                    }
                });
            }
            n
        })
    });
    g.finish();

    // A 30-pose session at 1 kHz as the wizard fits its gyroscope once the accelerometer is
    // fitted (on the worker): the turns between the poses, the still start as the bias.
    let k = SimConfig { rate_hz: 1000.0, ..Default::default() };
    let session = plumb::calib::simulate::simulate_session(k, random_truth(k.seed), Default::default(), None);
    let cal = calibrate_recording(&session, STANDARD_GRAVITY_MPS2, &CalibrateOptions::default(), &|_| {}).unwrap();
    let (times, rates) = session.gyro_channel().unwrap();
    let job = plumb::worker::GyroJob {
        times: times.clone(),
        rates: rates.to_vec(),
        units: Some(plumb::calib::recording::GyroUnits::Rad),
        poses: cal.intervals.iter().map(|iv| (iv.t_start, iv.t_end, iv.mean)).collect(),
        still_s: Some(30.0),
        leave_out_after: Vec::new(),
    };
    // On one of the pool's threads, as the worker runs it.
    c.bench_function("wizard_gyro_fit_1khz_30_poses", |b| {
        b.iter(|| rayon::scope(|_| job.run(&cal.fit.params).map(|g| g.solve.cost)))
    });

    // The gyroscope's own quaternion helpers against nalgebra's, integrating one turn of
    // 10 000 steps (1 kHz, 10 s): why they stand beside nalgebra.
    let rates: Vec<[f64; 3]> = (0..10_000)
        .map(|i| {
            let t = i as f64 * 1e-3;
            [0.5 * t.sin(), 0.3 * t.cos(), 0.2]
        })
        .collect();
    c.bench_function("gyro_helpers/own_qmul_exp_quat", |b| {
        b.iter(|| {
            let mut q = [1.0, 0.0, 0.0, 0.0];
            for w in rates.windows(2) {
                q = plumb::calib::gyro::qmul(
                    q,
                    plumb::calib::gyro::exp_quat(plumb::calib::gyro::magnus_step(w[0], w[1], 1e-3)),
                );
            }
            black_box(q)
        })
    });
    c.bench_function("gyro_helpers/nalgebra_unit_quaternion", |b| {
        b.iter(|| {
            let mut q = nalgebra::UnitQuaternion::identity();
            for w in rates.windows(2) {
                let phi = plumb::calib::gyro::magnus_step(w[0], w[1], 1e-3);
                q *= nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::from(phi));
            }
            black_box(q)
        })
    });

    c.bench_function("xsens_end_to_end", |b| {
        b.iter(|| {
            let rec = read_recording(&xsens(), &ReadOptions { units: Some(Units::Raw), ..Default::default() }).ok()?;
            calibrate_recording(&rec, 9.81744, &CalibrateOptions::default(), &|_| {}).ok().map(|c| c.fit.solve.cost)
        })
    });
}

criterion_group! {
    name = engine;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(engine);
