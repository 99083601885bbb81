//! In-motion levelling (issue 3, "initialisation ... with initial covariances
//! that say so") on the `circle` scenario, which starts in a level 2 m/s^2 turn.

mod common;

use common::*;
use ins_gps_sim::config::{GpsConfig, SimConfig};
use ins_gps_sim::ins::{Ins, InsConfig};
use ins_gps_sim::rng::{self, streams};
use ins_gps_sim::sim::engine::{SimEvent, Simulator};
use ins_gps_sim::sim::trajectory::{self, DEFAULT_ORIGIN};
use rand_distr::{Distribution, StandardNormal};

/// Initial attitude error (true - estimate, rad) and its claimed 1-sigma per NED axis.
fn init_error(seed: u64) -> Option<([f64; 3], [f64; 3])> {
    let sim_cfg = SimConfig { scenario: "circle".into(), seed, imu_rate_hz: 250.0, gps_rate_hz: 10.0, gps: GpsConfig::default(), ..SimConfig::default() };
    let mut sim = Simulator::new(sim_cfg.clone()).expect("valid simulator config");
    let cfg = InsConfig::for_sim(&sim_cfg);
    let mut ins = Ins::new(cfg).expect("valid filter config");
    let mut r = rng::stream(seed, streams::INIT);
    let z: f64 = StandardNormal.sample(&mut r);
    while sim.peek_next_time() <= 5_000_000_000 {
        match sim.step() {
            Ok(SimEvent::Imu { truth, sample }) => {
                if sample.t_ns == 0 {
                    ins.set_heading_hint(yaw_of(&truth.q_nb) + z * cfg.init.heading_std_rad);
                }
                let was = ins.is_initialised();
                let _ = ins.handle_imu(&sample);
                let _ = was;
            }
            Ok(SimEvent::Gps { truth, fix }) => {
                let was = ins.is_initialised();
                ins.handle_gps(&fix);
                if !was && ins.is_initialised() {
                    let out = ins.output()?;
                    // the filter's state is at the last IMU sample; truth here is at the fix time (same grid)
                    let e = errors(&out.nav, &truth)[2];
                    let s = out.std_pos_vel_att()[2];
                    return Some(([e.x, e.y, e.z], [s.x, s.y, s.z]));
                }
            }
            Err(_) => {}
        }
    }
    None
}

#[test]
fn probe() {
    let mut s = [0.0; 3];
    for seed in 1..=200 {
        let (e, sd) = init_error(seed).unwrap();
        if seed < 0 { println!("{seed}: e {:?} deg sd {:?} deg", e.map(f64::to_degrees), sd.map(f64::to_degrees)); }
        for k in 0..3 {
            s[k] += (e[k] / sd[k]).powi(2);
        }
    }
    println!("mean (e/sd)^2 {:?}", s.map(|x| x / 200.0));
    let _ = trajectory::scenario("circle", DEFAULT_ORIGIN);
}

#[test]
fn error_free_circle() {
    let mut truth = trajectory::scenario("circle", DEFAULT_ORIGIN).unwrap();
    let cfg = InsConfig::default();
    let mut ins = Ins::new(cfg).unwrap();
    let mut gps = WhiteGps::new(1);
    gps.pos_std = nalgebra::Vector3::repeat(1e-9);
    gps.vel_std = nalgebra::Vector3::repeat(1e-9);
    let t0 = truth.state_at(0);
    ins.set_heading_hint(yaw_of(&t0.q_nb));
    for k in 0..2000u64 {
        let t = truth.state_at(k * 4_000_000);
        let _ = ins.handle_imu(&perfect_imu(&t));
        if k % 25 == 0 {
            let was = ins.is_initialised();
            ins.handle_gps(&gps.fix(&t));
            if !was && ins.is_initialised() {
                let out = ins.output().unwrap();
                let e = errors(&out.nav, &t)[2];
                let s = out.std_pos_vel_att()[2];
                println!("t {} e {:?} deg sd {:?}", t.t_ns, e.map(f64::to_degrees), s.map(f64::to_degrees));
            }
        }
    }
}
