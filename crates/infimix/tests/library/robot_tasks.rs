//! The robot-skill problems: arm reaching and a point mass past obstacles.
//! Their definitions (closed forms, classes, symmetries) and short searches.

use infimix::problems::Problem;
use infimix::problems::arm::{ArmReach, Elbow};
use infimix::problems::registry::by_name;
use infimix::problems::via_obstacle::{Side, ViaObstacle};
use infimix::search::registry::Algorithm;
use infimix::search::session::{RunOptions, run};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// `x` with the y parameters negated: the movement mirrored in the x axis.
fn mirror(p: &ViaObstacle, x: &[f64]) -> Vec<f64> {
    let n = p.dmp().n_basis();
    let nominal = p.nominal();
    x.iter()
        .enumerate()
        .map(|(i, v)| {
            if i < n {
                *v
            } else {
                // weights w = nominal + x mirror to -w; the nominal y weights are 0.
                -(nominal[i] + v) - nominal[i]
            }
        })
        .collect()
}

#[test]
fn two_link_arm_closed_form_and_elbow_classes() {
    let arm = ArmReach::new(2).unwrap();
    let [up, down] = arm.elbow_solutions().unwrap();
    assert_eq!(arm.elbow(&up), Some(Elbow::Up));
    assert_eq!(arm.elbow(&down), Some(Elbow::Down));
    // The elbow of "up" lies above the line from the base (origin) to the target.
    assert!(arm.joint_positions(&up)[1][1] > 0.0);
    assert!(arm.joint_positions(&down)[1][1] < 0.0);
    // The exact maximisers are near the closed form, equally good, and mirror images.
    let opt = arm.known_optima().unwrap();
    assert!(dist(&opt[0], &up) < 5e-4 && dist(&opt[1], &down) < 5e-4);
    assert!((opt[0][0] + opt[1][0]).abs() < 1e-9 && (opt[0][1] + opt[1][1]).abs() < 1e-9);
    assert_eq!(arm.evaluate(&opt[0]), arm.evaluate(&opt[1]));
    // A general target: both closed-form solutions reach it.
    let arm = ArmReach::with("a", vec![1.0, 0.7], [0.4, 1.1], 1e-4).unwrap();
    for q in arm.elbow_solutions().unwrap() {
        let e = arm.end_effector(&q);
        assert!(dist(&e, &[0.4, 1.1]) < 1e-12, "{e:?}");
    }
    // An unreachable target has no closed form (and no known optima).
    let far = ArmReach::with("far", vec![1.0, 1.0], [3.0, 0.0], 1e-4).unwrap();
    assert!(far.elbow_solutions().is_none() && far.known_optima().is_none());
}

#[test]
fn dp_reps_finds_both_elbows_of_the_two_link_arm() {
    let p = by_name("arm-reach", None).unwrap();
    let arm = ArmReach::new(2).unwrap();
    let ik = arm.elbow_solutions().unwrap();
    let mut algo = Algorithm::by_name("dp-reps", p.bounds().clone(), 3).unwrap();
    let opts = RunOptions {
        max_evaluations: Some(20_000),
        ..Default::default()
    };
    let r = run(&mut algo, p.as_ref(), &opts).unwrap();
    for q in &ik {
        let d = r
            .solutions
            .iter()
            .map(|s| dist(&s.x, q))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-3, "closed form {q:?}: nearest solution at {d}");
    }
}

#[test]
fn via_obstacle_classes_by_winding_and_mirror_symmetry() {
    let p = ViaObstacle::one_obstacle();
    assert_eq!((p.dim(), p.class_count()), (10, 2));
    assert_eq!(p.class_name(0), "left");
    // Every parameter vector has a class; mirroring the movement swaps it.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let b = p.bounds().clone();
    let mut seen = [0usize; 2];
    for _ in 0..40 {
        let x: Vec<f64> = (0..p.dim())
            .map(|j| b.lower[j] + rng.random::<f64>() * (b.upper[j] - b.lower[j]))
            .collect();
        let c = p.class_of(&x).unwrap();
        seen[c] += 1;
        assert_eq!(p.class_of(&mirror(&p, &x)).unwrap(), 1 - c);
        let r = p.evaluate(&x);
        assert!((p.evaluate(&mirror(&p, &x)) - r).abs() <= 1e-12 * r.abs().max(1.0));
    }
    assert!(seen[0] > 5 && seen[1] > 5, "{seen:?}");
    // The best movements: one per class, mirror images, around the obstacle.
    let opt = p.class_optima();
    assert_eq!(opt.len(), 2);
    for o in opt {
        assert_eq!(p.class_of(&o.x).unwrap(), o.class);
        let w = p.winding_angles(&o.x).unwrap()[0];
        assert!((w.abs() - std::f64::consts::PI).abs() < 0.3, "winding {w}");
        let t = p.reward_terms(&o.x).unwrap();
        assert!(t.collision < 1e-3 && t.goal < 1e-3, "{t:?}");
    }
    assert_eq!(p.classify(&opt[0].x).unwrap(), vec![Side::Left]);
    // The left movement passes above the obstacle (travelling along +x).
    let traj = p.trajectory(&opt[0].x).unwrap();
    assert!(traj.iter().map(|q| q[1]).fold(f64::MIN, f64::max) > 0.2);
    assert!((opt[0].reward - opt[1].reward).abs() < 1e-9);
    assert_eq!(p.best_value(), Some(opt[0].reward.max(opt[1].reward)));
    // The demonstration (x = 0) drives through the obstacle.
    let straight = p.reward_terms(&[0.0; 10]).unwrap();
    assert!(straight.collision > 5.0, "{straight:?}");
}

#[test]
fn two_obstacles_have_four_classes_with_two_reward_levels() {
    let p = ViaObstacle::two_obstacles();
    assert_eq!((p.dim(), p.class_count()), (20, 4));
    assert_eq!(p.class_name(2), "left-right");
    let opt = p.class_optima();
    for o in opt {
        assert_eq!(
            p.class_of(&o.x).unwrap(),
            o.class,
            "{}",
            p.class_name(o.class)
        );
        let t = p.reward_terms(&o.x).unwrap();
        assert!(t.collision < 1e-3, "{}: {t:?}", p.class_name(o.class));
    }
    // Arcs (left-left, right-right) and slaloms are mirror pairs; arcs are better.
    assert!((opt[0].reward - opt[3].reward).abs() < 1e-9);
    assert!((opt[1].reward - opt[2].reward).abs() < 1e-9);
    assert!(opt[0].reward > opt[1].reward + 0.01);
}

#[test]
fn reps_finds_one_class() {
    let p = ViaObstacle::one_obstacle();
    let mut algo = Algorithm::by_name("reps", p.bounds().clone(), 0).unwrap();
    let opts = RunOptions {
        max_evaluations: Some(30_000),
        ..Default::default()
    };
    let r = run(&mut algo, &p, &opts).unwrap();
    assert_eq!(r.solutions.len(), 1);
    let x = &r.solutions[0].x;
    let c = p.class_of(x).unwrap();
    // It converges into one class, close to that class's best movement.
    assert!(p.evaluate(x) > p.class_optima()[c].reward - 0.01);
}

#[test]
fn bad_lengths_give_nan_or_errors() {
    let p = ViaObstacle::one_obstacle();
    assert!(p.evaluate(&[0.0; 3]).is_nan());
    assert!(p.class_of(&[0.0; 3]).is_err());
    let arm = ArmReach::new(5).unwrap();
    assert!(arm.evaluate(&[0.0; 2]).is_nan());
}

#[test]
fn solution_classes_by_name_through_the_problem_trait() {
    // The classes of the known optima, as a user of `by_name` sees them.
    let arm = by_name("arm-reach", None).unwrap();
    let mut names: Vec<String> = arm
        .known_optima()
        .unwrap()
        .iter()
        .map(|q| arm.solution_class(q).unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["elbow down", "elbow up"]);
    let arm5 = by_name("arm-reach:5", None).unwrap();
    assert_eq!(
        arm5.solution_class(&[0.1, -0.2, 0.3, -0.4, 0.5]).unwrap(),
        "bends 0101"
    );
    let via2 = by_name("via-obstacle:2", None).unwrap();
    let mut names: Vec<String> = via2
        .known_optima()
        .unwrap()
        .iter()
        .map(|x| via2.solution_class(x).unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["left-left", "left-right", "right-left", "right-right"]
    );
    // A wrong length has no class; a problem without classes has none.
    assert_eq!(via2.solution_class(&[0.0; 3]), None);
    assert_eq!(arm.solution_class(&[0.0; 3]), None);
    let h = by_name("himmelblau", None).unwrap();
    assert_eq!(h.solution_class(&[3.0, 2.0]), None);
}
