//! Every controller rejects bad parameters (wrong shapes, NaN, negative limits) with a
//! `ParamError` naming the field.

use flexcore::control::{
    CollocatedPfl, ComputedTorque, Controller, EnergySwingUp, FlexibleJointBackstepping,
    FlexibleJointParams, JointPd, LuenbergerObserver, NonCollocatedPfl, ObserverSpec, Reference,
    Saturated, SeedBackstepping, SingularPolicy, StateFeedback, SwitchCondition, Switching,
    ZeroInput,
};
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::ParamError;
use std::f64::consts::PI;
use std::sync::Arc;

fn acrobot() -> TwoLinkArm {
    TwoLinkArm::new(TwoLinkParams::spong1995()).unwrap()
}
fn full() -> TwoLinkArm {
    let mut p = TwoLinkParams::spong1995();
    p.actuated = [true, true];
    TwoLinkArm::new(p).unwrap()
}
fn sp(n: usize) -> Reference {
    Reference::setpoint(vec![0.0; n]).unwrap()
}
fn field<T>(r: Result<T, ParamError>) -> String {
    match r {
        Ok(_) => panic!("accepted bad parameters"),
        Err(e) => {
            assert!(!e.to_string().is_empty());
            e.field
        }
    }
}

#[test]
fn joint_pd() {
    assert_eq!(
        field(JointPd::new(full(), sp(2), vec![1.0], vec![1.0, 1.0], true)),
        "kp"
    );
    assert_eq!(
        field(JointPd::new(
            full(),
            sp(2),
            vec![1.0, -2.0],
            vec![1.0, 1.0],
            true
        )),
        "kp[1]"
    );
    assert_eq!(
        field(JointPd::new(
            full(),
            sp(2),
            vec![1.0, 2.0],
            vec![f64::NAN, 1.0],
            true
        )),
        "kd[0]"
    );
    assert_eq!(
        field(JointPd::new(
            full(),
            sp(1),
            vec![1.0, 2.0],
            vec![1.0, 1.0],
            true
        )),
        "reference"
    );
}

#[test]
fn computed_torque() {
    assert_eq!(
        field(ComputedTorque::new(
            full(),
            sp(2),
            vec![1.0; 3],
            vec![1.0; 2]
        )),
        "kp"
    );
    assert_eq!(
        field(ComputedTorque::new(
            full(),
            sp(2),
            vec![1.0; 2],
            vec![1.0, f64::NAN]
        )),
        "kd[1]"
    );
    assert_eq!(
        field(ComputedTorque::new(
            acrobot(),
            sp(2),
            vec![1.0; 2],
            vec![1.0; 2]
        )),
        "model"
    );
    assert_eq!(
        field(ComputedTorque::new(
            full(),
            sp(3),
            vec![1.0; 2],
            vec![1.0; 2]
        )),
        "reference"
    );
    // Full row-major gain matrices are accepted.
    assert!(ComputedTorque::new(full(), sp(2), vec![1.0, 0.1, 0.1, 1.0], vec![1.0; 2]).is_ok());
}

#[test]
fn pfl() {
    assert_eq!(
        field(CollocatedPfl::new(
            acrobot(),
            sp(1),
            vec![1.0, 2.0, 3.0],
            vec![1.0]
        )),
        "kp"
    );
    assert_eq!(
        field(CollocatedPfl::new(acrobot(), sp(2), vec![1.0], vec![1.0])),
        "reference"
    );
    assert_eq!(
        field(CollocatedPfl::new(
            acrobot(),
            sp(1),
            vec![1.0],
            vec![f64::INFINITY]
        )),
        "kd[0]"
    );
    let nc = |det_min, kp: Vec<f64>| {
        NonCollocatedPfl::new(
            acrobot(),
            sp(1),
            kp,
            vec![1.0],
            det_min,
            SingularPolicy::Nan,
        )
    };
    assert_eq!(field(nc(-1e-6, vec![1.0])), "det_min");
    assert_eq!(field(nc(f64::NAN, vec![1.0])), "det_min");
    assert_eq!(field(nc(1e-6, vec![])), "kp");
    // Fully actuated: no passive coordinate to linearize.
    assert_eq!(
        field(NonCollocatedPfl::new(
            full(),
            sp(0),
            vec![],
            vec![],
            1e-6,
            SingularPolicy::Nan
        )),
        "model"
    );
}

#[test]
fn swing_up_and_backstepping() {
    let su = |q: &[f64], k3, u_max| EnergySwingUp::new(acrobot(), q, 20.0, 5.0, k3, u_max);
    assert_eq!(field(su(&[PI, 0.0], 1.0, -20.0)), "u_max");
    assert_eq!(field(su(&[PI, 0.0], 1.0, 0.0)), "u_max");
    assert_eq!(field(su(&[PI, 0.0], f64::NAN, 20.0)), "k3");
    assert_eq!(field(su(&[PI], 1.0, 20.0)), "q_top");
    assert_eq!(
        field(EnergySwingUp::new(full(), &[PI, 0.0], 1.0, 1.0, 1.0, 1.0)),
        "model"
    );

    assert_eq!(
        field(SeedBackstepping::new(acrobot(), 1.0, 1.0, 1.0, -1.0)),
        "k4"
    );
    assert_eq!(
        field(SeedBackstepping::new(acrobot(), f64::NAN, 1.0, 1.0, 1.0)),
        "k1"
    );
    assert_eq!(
        field(SeedBackstepping::new(full(), 1.0, 1.0, 1.0, 1.0)),
        "model"
    );

    let p = FlexibleJointParams {
        link_inertia: 1.0,
        motor_inertia: 0.1,
        stiffness: 50.0,
        mgl: 5.0,
    };
    assert_eq!(
        field(FlexibleJointBackstepping::new(p, [1.0, 1.0, 0.0, 1.0], 0.0)),
        "gains[2]"
    );
    assert_eq!(
        field(FlexibleJointBackstepping::new(p, [1.0; 4], f64::NAN)),
        "q1_ref"
    );
    let bad = FlexibleJointParams {
        stiffness: -1.0,
        ..p
    };
    assert_eq!(
        field(FlexibleJointBackstepping::new(bad, [1.0; 4], 0.0)),
        "stiffness"
    );
    let bad = FlexibleJointParams { mgl: -1.0, ..p };
    assert_eq!(
        field(FlexibleJointBackstepping::new(bad, [1.0; 4], 0.0)),
        "mgl"
    );
}

#[test]
fn combinators() {
    let z: Arc<dyn Controller> = Arc::new(ZeroInput::new(4, 1));
    assert_eq!(field(Saturated::symmetric(z.clone(), -1.0)), "u_max");
    assert_eq!(
        field(Saturated::new(z.clone(), vec![-1.0, -1.0], vec![1.0])),
        "u_min"
    );
    assert_eq!(
        field(Saturated::new(z.clone(), vec![2.0], vec![1.0])),
        "u_min[0], u_max[0]"
    );
    assert_eq!(
        field(Saturated::new(z.clone(), vec![f64::NAN], vec![1.0])),
        "u_min[0], u_max[0]"
    );

    let ball = SwitchCondition::ball(vec![0.0; 4], vec![1.0; 4], vec![false; 4]).unwrap();
    let z2: Arc<dyn Controller> = Arc::new(ZeroInput::new(4, 2));
    assert_eq!(field(Switching::new(z.clone(), z2, ball.clone())), "second");
    let ball3 = SwitchCondition::ball(vec![0.0; 3], vec![1.0; 3], vec![false; 3]).unwrap();
    assert_eq!(
        field(Switching::new(z.clone(), z.clone(), ball3)),
        "condition"
    );
    assert_eq!(
        field(SwitchCondition::ball(
            vec![0.0; 2],
            vec![1.0, -1.0],
            vec![false; 2]
        )),
        "scale[1]"
    );
    assert_eq!(
        field(SwitchCondition::ball(
            vec![0.0; 2],
            vec![1.0, f64::NAN],
            vec![false; 2]
        )),
        "scale[1]"
    );
    assert_eq!(
        field(SwitchCondition::ball(
            vec![0.0; 2],
            vec![1.0; 2],
            vec![false]
        )),
        // The flags come with the model (one per state): the center is the one that misfits.
        "center"
    );
    assert_eq!(
        field(SwitchCondition::quadratic(
            vec![0.0; 2],
            vec![1.0; 3],
            vec![false; 2],
            1.0
        )),
        "P"
    );
    assert_eq!(
        field(SwitchCondition::quadratic(
            vec![0.0; 2],
            vec![1.0; 4],
            vec![false; 2],
            -1.0
        )),
        "level"
    );
    // StateFeedback (existing) also names its fields.
    assert_eq!(
        field(StateFeedback::new(
            4,
            1,
            vec![0.0; 3],
            vec![0.0; 4],
            vec![0.0],
            vec![-1.0],
            vec![1.0],
            vec![false; 4]
        )),
        "K"
    );
}

#[test]
fn observer() {
    let good = || {
        ObserverSpec::full_order(
            2,
            1,
            1,
            vec![0.0, 1.0, 0.0, 0.0],
            vec![0.0, 1.0],
            vec![1.0, 0.0],
            vec![2.0, 1.0],
            vec![1.0, 1.0],
            0.01,
        )
    };
    assert!(LuenbergerObserver::new(good()).is_ok());
    let with = |f: &dyn Fn(&mut ObserverSpec)| {
        let mut s = good();
        f(&mut s);
        field(LuenbergerObserver::new(s))
    };
    assert_eq!(with(&|s| s.a = vec![0.0; 3]), "A");
    assert_eq!(with(&|s| s.b = vec![0.0; 3]), "B");
    assert_eq!(with(&|s| s.l[1] = f64::NAN), "L[1, 0]");
    assert_eq!(with(&|s| s.k = vec![1.0]), "K");
    assert_eq!(with(&|s| s.c_meas = vec![1.0]), "C_meas");
    assert_eq!(with(&|s| s.noise_std = vec![-0.1]), "noise_std[0]");
    assert_eq!(with(&|s| s.period = 0.0), "period");
    assert_eq!(with(&|s| s.u_max = vec![f64::NAN]), "u_min[0], u_max[0]");
    assert_eq!(
        with(&|s| {
            s.u_min = vec![1.0];
            s.u_max = vec![-1.0]
        }),
        "u_min[0], u_max[0]"
    );
    assert_eq!(with(&|s| s.xhat0 = vec![0.0; 3]), "xhat0");
    assert_eq!(with(&|s| s.x_op[0] = f64::NAN), "x_op[0]");
}

#[test]
fn references() {
    assert_eq!(
        field(Reference::quintic(vec![0.0; 2], vec![1.0], 0.0, 1.0)),
        "q1"
    );
    assert_eq!(
        field(Reference::quintic(vec![0.0], vec![1.0], f64::NAN, 1.0)),
        "t0"
    );
    assert_eq!(
        field(Reference::step(vec![0.0], vec![1.0], f64::INFINITY)),
        "t_step"
    );
    assert_eq!(field(Reference::piecewise_linear(vec![], vec![])), "times");
    assert_eq!(
        field(Reference::piecewise_linear(
            vec![0.0, 1.0],
            vec![1.0, 2.0, 3.0]
        )),
        "values"
    );
    assert_eq!(
        field(Reference::sinusoid(
            vec![0.0],
            vec![1.0],
            vec![f64::NAN],
            vec![0.0]
        )),
        "omega[0]"
    );
}

/// The registry: unique kind and parameter names, every one documented; a kind built through
/// it computes what the law built directly computes; names, defaults and bounds are checked.
#[test]
fn registry() {
    use flexcore::control::registry::{Params, Value};
    use flexcore::control::{build, build_free, kind, KINDS};
    let mut names: Vec<&str> = KINDS.iter().map(|k| k.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), KINDS.len());
    for k in KINDS {
        assert!(!k.doc.is_empty(), "{}", k.name);
        for (i, p) in k.params.iter().enumerate() {
            assert!(!p.doc.is_empty(), "{}.{}", k.name, p.name);
            assert!(k.params[..i].iter().all(|q| q.name != p.name));
        }
    }
    let given = |kp: f64| {
        vec![
            ("reference".to_string(), Value::Reference(sp(1))),
            ("kp".to_string(), Value::Array(vec![kp], vec![])),
            ("kd".to_string(), Value::Array(vec![2.0], vec![1])),
        ]
    };
    let p = Params::new(kind("joint_pd").unwrap(), given(3.0)).unwrap();
    let via = build(&acrobot(), &p).unwrap().controller;
    let direct = JointPd::new(acrobot(), sp(1), vec![3.0], vec![2.0], false).unwrap();
    let x = [0.3, -0.2, 0.1, 0.4];
    let (mut a, mut b) = ([0.0], [0.0]);
    via.instance().control(0, 0.0, &x, &mut a);
    direct.instance().control(0, 0.0, &x, &mut b);
    assert_eq!(a[0].to_bits(), b[0].to_bits());
    assert!(build_free(&p).is_err());
    let nan = Params::new(kind("joint_pd").unwrap(), given(f64::NAN)).unwrap();
    assert!(field(build(&acrobot(), &nan).map(|_| ())).starts_with("kp"));
    let short = vec![("reference".to_string(), Value::Reference(sp(1)))];
    assert_eq!(field(Params::new(kind("joint_pd").unwrap(), short)), "kp");
    assert_eq!(field(kind("no_pid")), "kind");
    let seed = Params::new(kind("seed_backstepping").unwrap(), vec![]).unwrap();
    assert_eq!(seed.real("k3").unwrap(), 10.0);
    let bad = vec![("k4".to_string(), Value::Real(-1.0))];
    assert_eq!(
        field(Params::new(kind("seed_backstepping").unwrap(), bad)),
        "k4"
    );
}

/// A list-of-arrays parameter (the MLP's layers) is checked from its one declaration,
/// `weights[k]` `(n_{k+1}, n_k)` and `biases[k]` `(n_{k+1},)`: rank, chaining between
/// consecutive entries, agreement between the two lists; and the network built from the
/// lists equals the one built from the flat layout, bit for bit.
#[test]
fn array_lists_chain_their_shapes() {
    use flexcore::control::mlp::{Activation, OutputMap};
    use flexcore::control::registry::{Params, Value};
    use flexcore::control::{build_free, kind, Mlp};
    let mlp = kind("mlp").unwrap();
    let layers = |shapes: &[(usize, usize)]| {
        Value::Arrays(
            shapes
                .iter()
                .map(|&(r, c)| ((0..r * c).map(|i| 0.1 * i as f64).collect(), vec![r, c]))
                .collect(),
        )
    };
    let message = |given: Vec<(String, Value)>| match Params::new(mlp, given) {
        Ok(_) => panic!("accepted bad layers"),
        Err(e) => e.to_string(),
    };
    let w = |shapes: &[(usize, usize)]| vec![("weights".to_string(), layers(shapes))];
    assert_eq!(
        message(w(&[(3, 4), (2, 5)])),
        "mlp.weights[1] = shape (2, 5) is invalid: expected (n_2, n_1) with n_1 = 3, the size \
         weights[0] gives"
    );
    assert_eq!(
        message(vec![("weights".to_string(), Value::Arrays(vec![]))]),
        "mlp.weights = an empty list is invalid: expected at least one array"
    );
    assert_eq!(
        message(vec![(
            "weights".to_string(),
            Value::Arrays(vec![(vec![1.0; 3], vec![3])])
        )]),
        "mlp.weights[0] = shape (3,) is invalid: expected shape (n_1, n_0) with n_1 >= 1, \
         n_0 >= 1"
    );
    let mut with_biases = w(&[(3, 4), (1, 3)]);
    with_biases.push((
        "biases".to_string(),
        Value::Arrays(vec![(vec![0.0; 3], vec![3]), (vec![0.0; 2], vec![2])]),
    ));
    assert_eq!(
        message(with_biases),
        "mlp.biases[1] = shape (2,) is invalid: expected (n_2,) with n_2 = 1, the size \
         weights[1] gives"
    );
    let mut one_bias = w(&[(3, 4), (1, 3)]);
    one_bias.push((
        "biases".to_string(),
        Value::Arrays(vec![(vec![0.0; 3], vec![3])]),
    ));
    assert_eq!(
        message(one_bias),
        "mlp.biases = 1 entries is invalid: expected 2 entries, one per entry of weights"
    );
    assert!(Params::check_given(mlp, &w(&[(3, 4), (1, 2)])).is_err());

    // Built from the lists (biases omitted: zeros) = built from the flat layout.
    let p = Params::new(mlp, w(&[(3, 4), (1, 3)])).unwrap();
    let via = build_free(&p).unwrap().controller;
    let mut flat: Vec<f64> = (0..12).map(|i| 0.1 * i as f64).collect();
    flat.extend([0.0; 3]);
    flat.extend((0..3).map(|i| 0.1 * i as f64));
    flat.push(0.0);
    let direct = Mlp::new(
        vec![4, 3, 1],
        flat,
        Activation::Tanh,
        OutputMap::Tanh,
        vec![0.0; 4],
        vec![1.0; 4],
        vec![false; 4],
        vec![1.0],
        vec![f64::INFINITY],
    )
    .unwrap();
    let x = [0.3, -0.2, 0.1, 0.4];
    let (mut a, mut b) = ([0.0], [0.0]);
    via.instance().control(0, 0.0, &x, &mut a);
    direct.instance().control(0, 0.0, &x, &mut b);
    assert_eq!(a[0].to_bits(), b[0].to_bits());
}

/// Rows (a fuzzy controller's sets) are checked cell by cell from the declaration, and the
/// points per set by the law: `sets[0].shape = 'bell' is invalid`.
#[test]
fn rows_check_every_cell() {
    use flexcore::control::registry::{Params, Value};
    use flexcore::control::{build_free, kind};
    let fuzzy = kind("fuzzy").unwrap();
    let given = |shape: &str, points: Vec<f64>| {
        let n = points.len();
        vec![
            ("nu".to_string(), Value::Count(1)),
            (
                "input_matrix".to_string(),
                Value::Array(vec![1.0, 0.0], vec![1, 2]),
            ),
            (
                "sets".to_string(),
                Value::Rows(vec![vec![
                    Value::Count(0),
                    Value::Text(shape.to_string()),
                    Value::Array(points, vec![n]),
                ]]),
            ),
            ("rules".to_string(), Value::Array(vec![0.0], vec![1, 1])),
            (
                "consequents".to_string(),
                Value::Array(vec![1.0, 0.0], vec![1, 1, 2]),
            ),
        ]
    };
    let message = |r: Result<(), flexcore::ParamError>| r.unwrap_err().to_string();
    assert_eq!(
        message(Params::new(fuzzy, given("bell", vec![0.0, 1.0])).map(|_| ())),
        "sets[0].shape = 'bell' is invalid: expected 'triangular' or 'trapezoidal' or 'gaussian'"
    );
    let built = |shape: &str, points: Vec<f64>| {
        build_free(&Params::new(fuzzy, given(shape, points)).unwrap()).map(|_| ())
    };
    assert_eq!(
        message(built("triangular", vec![0.0; 5])),
        "sets[0].points = shape (5,) is invalid: expected at most 4 points"
    );
    assert_eq!(
        message(built("triangular", vec![2.0, 1.0, 0.0])),
        "sets[0] = [2.0, 1.0, 0.0] is invalid: expected a triangle a <= b <= c"
    );
    assert!(built("gaussian", vec![0.0, 1.0]).is_ok());
    let mut wrong_cells = given("gaussian", vec![0.0, 1.0]);
    wrong_cells[2].1 = Value::Rows(vec![vec![Value::Count(0)]]);
    assert_eq!(
        message(Params::new(fuzzy, wrong_cells).map(|_| ())),
        "sets[0] = 1 cells is invalid: expected a row (input, shape, points)"
    );
}

/// What needs the model is checked when the law meets it (`build_for`): the family of a
/// design for one plant, and sizes the model fixes (`C (nu, nq)`).
#[test]
fn build_for_checks_the_plant() {
    use flexcore::control::registry::{Params, Value};
    use flexcore::control::{build_for, kind};
    use flexcore::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
    let fjb = kind("flexible_joint_backstepping").unwrap();
    let mut plant: Vec<(String, Value)> = ["link_inertia", "motor_inertia", "stiffness", "mgl"]
        .iter()
        .map(|n| (n.to_string(), Value::Real(1.0)))
        .collect();
    plant.push(("gains".to_string(), Value::Array(vec![2.0; 4], vec![4])));
    let p = Params::new(fjb, plant).unwrap();
    let joint = ElasticJoint::new(0.1, 50.0);
    let arm = FlexibleJointArm::single_link(1.0, 1.0, 0.5, 0.1, [0.0, -9.81], joint).unwrap();
    assert!(build_for(&arm, &p).is_ok());
    // The Acrobot has the same sizes (nx = 4, nu = 1) but another state.
    assert_eq!(
        build_for(&acrobot(), &p)
            .map(|_| ())
            .unwrap_err()
            .to_string(),
        "flexible_joint_backstepping.model = a TwoLinkArm with nx = 4, nu = 1 is invalid: \
         expected a single-link FlexibleJointArm (nx = 4, nu = 1)"
    );
    let ol = kind("output_linearization").unwrap();
    let given = |cols: usize| {
        vec![
            (
                "C".to_string(),
                Value::Array(vec![1.0; cols], vec![1, cols]),
            ),
            ("reference".to_string(), Value::Reference(sp(1))),
            ("kp".to_string(), Value::Array(vec![1.0], vec![])),
            ("kd".to_string(), Value::Array(vec![1.0], vec![])),
        ]
    };
    assert_eq!(
        build_for(&acrobot(), &Params::new(ol, given(3)).unwrap())
            .map(|_| ())
            .unwrap_err()
            .to_string(),
        "output_linearization.C = shape (1, 3) is invalid: expected the model's (nu, nq) = (1, 2)"
    );
    assert!(build_for(&acrobot(), &Params::new(ol, given(2)).unwrap()).is_ok());
}
