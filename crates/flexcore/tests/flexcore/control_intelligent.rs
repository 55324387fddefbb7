//! The MLP policy and the fuzzy controller: outputs against hand-computed values, no
//! allocation in `control`, and bad parameters rejected with the field named. (Random
//! weights and rule bases are compared with numpy and a direct Python implementation in
//! `tests/test_controllers_intelligent.py`.)

use flexcore::control::fuzzy::{Defuzzification, FuzzyMethod, MamdaniOutputs, Membership, TNorm};
use flexcore::control::mlp::{weight_count, Activation, OutputMap};
use flexcore::control::{Controller, Fuzzy, Mlp};

use crate::support::{allocations, SplitMix};

fn mlp(sizes: Vec<usize>, weights: Vec<f64>, act: Activation, out: OutputMap) -> Mlp {
    let (n_in, n_out) = (sizes[0], *sizes.last().unwrap());
    Mlp::new(
        sizes,
        weights,
        act,
        out,
        vec![0.0; n_in],
        vec![1.0; n_in],
        vec![false; n_in],
        vec![1.0; n_out],
        vec![f64::INFINITY; n_out],
    )
    .unwrap()
}

#[test]
fn mlp_matches_a_hand_computed_network() {
    // 2 -> 2 -> 1: W1 = [[1, -1], [0.5, 2]], b1 = [0.1, -0.2], W2 = [[3, -4]], b2 = [0.5].
    let w = vec![1.0, -1.0, 0.5, 2.0, 0.1, -0.2, 3.0, -4.0, 0.5];
    let x = [0.3, -0.7];
    let h = [(0.3 + 0.7 + 0.1_f64).tanh(), (0.15 - 1.4 - 0.2_f64).tanh()];
    let want = 3.0 * h[0] - 4.0 * h[1] + 0.5;
    let c = mlp(
        vec![2, 2, 1],
        w.clone(),
        Activation::Tanh,
        OutputMap::Linear,
    );
    let mut u = [0.0];
    c.instance().control(0, 0.0, &x, &mut u);
    assert!((u[0] - want).abs() < 1e-15, "{} vs {want}", u[0]);
    let relu = mlp(vec![2, 2, 1], w, Activation::Relu, OutputMap::Tanh);
    relu.instance().control(0, 0.0, &x, &mut u);
    let want = (3.0 * 1.1 - 4.0 * 0.0 + 0.5_f64).tanh();
    assert!((u[0] - want).abs() < 1e-15);
}

#[test]
fn mlp_scales_clamps_and_rejects_bad_shapes() {
    let sizes = vec![1, 1];
    let c = Mlp::new(
        sizes.clone(),
        vec![10.0, 0.0],
        Activation::Tanh,
        OutputMap::Linear,
        vec![1.0],
        vec![2.0],
        vec![false],
        vec![3.0],
        vec![5.0],
    )
    .unwrap();
    let mut u = [0.0];
    // z = (1.1 - 1) / 2 = 0.05, y = 0.5, u = 1.5
    c.instance().control(0, 0.0, &[1.1], &mut u);
    assert!((u[0] - 1.5).abs() < 1e-14);
    c.instance().control(0, 0.0, &[3.0], &mut u);
    assert_eq!(u[0], 5.0);
    assert_eq!(weight_count(&[3, 4, 2]), 3 * 4 + 4 + 4 * 2 + 2);
    let bad = |sizes: Vec<usize>, w: Vec<f64>| {
        Mlp::new(
            sizes,
            w,
            Activation::Tanh,
            OutputMap::Linear,
            vec![0.0],
            vec![1.0],
            vec![false],
            vec![1.0],
            vec![1.0],
        )
        .unwrap_err()
        .field
    };
    assert_eq!(bad(vec![1, 1], vec![1.0]), "weights");
    assert_eq!(bad(vec![1], vec![]), "sizes");
    assert_eq!(bad(vec![1, 1], vec![f64::NAN, 0.0]), "weights[0]");
}

fn sugeno() -> Fuzzy {
    // Two inputs (error, rate), three triangular sets on each, nine rules, u = kp e + kd ed.
    let mut sets = Vec::new();
    for input in 0..2 {
        sets.push((input, Membership::Triangular(-2.0, -1.0, 0.0)));
        sets.push((input, Membership::Triangular(-1.0, 0.0, 1.0)));
        sets.push((input, Membership::Triangular(0.0, 1.0, 2.0)));
    }
    let mut rules = Vec::new();
    let mut cons = Vec::new();
    for a in 0..3 {
        for b in 0..3 {
            rules.push(Some(a));
            rules.push(Some(3 + b));
            cons.extend([-2.0, -0.5, 0.1 * (a as f64 - b as f64)]);
        }
    }
    Fuzzy::new(
        2,
        1,
        vec![1.0, 0.0, 0.0, 1.0],
        vec![0.0, 0.0],
        vec![false, false],
        sets,
        rules,
        TNorm::Product,
        FuzzyMethod::Sugeno,
        cons,
        None,
        vec![f64::INFINITY],
    )
    .unwrap()
}

#[test]
fn sugeno_with_a_partition_of_unity_is_the_weighted_average() {
    let c = sugeno();
    let (e, ed) = (0.3, -0.6);
    // Memberships: e: set1 0.7, set2 0.3; ed: set0 0.6, set1 0.4 (sums of products = 1).
    let me = [0.0, 0.7, 0.3];
    let md = [0.6, 0.4, 0.0];
    let mut want = 0.0;
    for (a, ma) in me.iter().enumerate() {
        for (b, mb) in md.iter().enumerate() {
            want += ma * mb * (-2.0 * e - 0.5 * ed + 0.1 * (a as f64 - b as f64));
        }
    }
    let mut u = [0.0];
    c.instance().control(0, 0.0, &[e, ed], &mut u);
    assert!((u[0] - want).abs() < 1e-14, "{} vs {want}", u[0]);
    // Outside every set nothing fires: the output is 0, not NaN.
    c.instance().control(0, 0.0, &[5.0, 5.0], &mut u);
    assert_eq!(u[0], 0.0);
}

#[test]
fn mamdani_centroid_of_one_symmetric_set_is_its_centre() {
    let sets = vec![(
        0,
        Membership::Trapezoidal(f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0, 1.0),
    )];
    let c = Fuzzy::new(
        1,
        1,
        vec![1.0],
        vec![0.0],
        vec![false],
        sets,
        vec![Some(0)],
        TNorm::Min,
        FuzzyMethod::Mamdani,
        vec![],
        Some(MamdaniOutputs {
            sets: vec![Membership::Triangular(-1.0, 0.5, 2.0)],
            set_output: vec![0],
            rule_outputs: vec![Some(0)],
            defuzzification: Defuzzification::Centroid,
            universe: vec![(-3.0, 3.0)],
            resolution: 61,
        }),
        vec![f64::INFINITY],
    )
    .unwrap();
    let mut u = [0.0];
    // Firing 0.5 clips the triangle into a symmetric trapezoid centred at 0.5.
    c.instance().control(0, 0.0, &[0.5], &mut u);
    assert!((u[0] - 0.5).abs() < 1e-12, "{}", u[0]);
}

#[test]
fn fuzzy_rejects_an_empty_rule_base_and_foreign_sets() {
    let sets = vec![(0, Membership::Triangular(-1.0, 0.0, 1.0))];
    let make = |rules: Vec<Option<usize>>, sets: Vec<(usize, Membership)>| {
        Fuzzy::new(
            1,
            1,
            vec![1.0],
            vec![0.0],
            vec![false],
            sets,
            rules.clone(),
            TNorm::Product,
            FuzzyMethod::Sugeno,
            vec![0.0; rules.len() * 2],
            None,
            vec![1.0],
        )
    };
    assert_eq!(make(vec![], sets.clone()).unwrap_err().field, "rules");
    assert_eq!(
        make(vec![None], sets.clone()).unwrap_err().field,
        "rules[0]"
    );
    assert_eq!(make(vec![Some(0)], vec![]).unwrap_err().field, "sets");
    assert!(Membership::from_row(0.0, &[1.0, 0.0, 2.0, 0.0], "sets[0]").is_err());
    assert!(Membership::from_row(2.0, &[0.0, 0.0, 0.0, 0.0], "sets[0]").is_err());
    assert!(Membership::from_row(7.0, &[0.0, 1.0, 2.0, 3.0], "sets[0]").is_err());
}

#[test]
fn mlp_and_fuzzy_do_not_allocate_in_control() {
    let mut rng = SplitMix::new(7);
    let sizes = vec![4, 16, 8, 1];
    let w: Vec<f64> = (0..weight_count(&sizes))
        .map(|_| rng.uniform(-1.0, 1.0))
        .collect();
    let m = mlp(sizes, w, Activation::Relu, OutputMap::Tanh);
    let f = sugeno();
    for c in [&m as &dyn Controller, &f as &dyn Controller] {
        let mut inst = c.instance();
        let mut x = vec![0.0; c.nx()];
        let mut u = vec![0.0; c.nu()];
        inst.reset(0, &x);
        let before = allocations();
        for k in 0..1000 {
            for (i, v) in x.iter_mut().enumerate() {
                *v = (0.01 * k as f64 * (i + 1) as f64).sin();
            }
            inst.control(k, 0.0, &x, &mut u);
        }
        assert_eq!(allocations() - before, 0);
    }
}
