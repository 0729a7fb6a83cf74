mod common;
use common::*;
use tompc_core::qp::QpBackend;
use tompc_qp_backends::DenseActiveSet;

#[test]
fn dense_smoke() {
    let mut bad = 0;
    for seed in 0..4000u64 {
        let mut rng = Rng::new(seed + 1000);
        let n = 1 + rng.below(40);
        let m = rng.below(81);
        let spd = rng.chance(0.5);
        let g = feasible_qp(seed, n, m, spd);
        let mut s = DenseActiveSet::new();
        s.setup(&g.qp).unwrap();
        let sol = s.solve().unwrap().clone();
        let k = g.qp.kkt_residuals(sol.x.as_ref(), sol.y.as_ref());
        let rel = (sol.objective - g.f_opt).abs() / (1.0 + g.f_opt.abs());
        let dx = (0..n).fold(0.0f64, |a, j| a.max((sol.x[j] - g.x_opt[j]).abs()));
        if !(sol.status.is_solved()
            && rel < 1e-6
            && (!spd || dx < 1e-5)
            && k.dual < 1e-6
            && k.primal < 1e-6)
        {
            bad += 1;
            println!("seed {seed} n {n} m {m} spd {spd}: {:?} it {} rel {rel:e} dx {dx:e} kkt {k:?} reg {}", sol.status, sol.iterations, s.is_regularised());
        }
        let inf = infeasible_qp(seed, n, m, spd);
        let mut s = DenseActiveSet::new();
        s.setup(&inf).unwrap();
        let sol = s.solve().unwrap();
        if sol.status != tompc_core::qp::QpStatus::PrimalInfeasible {
            bad += 1;
            println!(
                "INFEAS seed {seed} n {n} m {m} spd {spd}: {:?} it {}",
                sol.status, sol.iterations
            );
        }
    }
    assert_eq!(bad, 0);
}
