//! `f_x`, `f_u` of the integrated dynamics from the ABA derivatives.

use super::{Integrator, RobotDynamics};
use faer::reborrow::ReborrowMut;
use faer::MatMut;
use tompc_multibody::Data;

impl RobotDynamics {
    /// `f_x`, `f_u` from the ABA derivatives in `mb`, block by block (see the type's doc).
    pub(super) fn fill_jacobians(
        &self,
        mb: &Data,
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) {
        let (n, dt) = (self.nv(), self.dt);
        let (Some(mut fxc), Some(mut fuc)) = (
            fx.rb_mut().try_as_col_major_mut(),
            fu.rb_mut().try_as_col_major_mut(),
        ) else {
            return self.fill_jacobians_indexed(mb, fx, fu);
        };
        // contiguous columns (the solvers' `Mat`s): the entries of `fill_jacobians_indexed`,
        // column by column through slices
        let dt2 = dt * dt;
        let semi = self.integrator == Integrator::SemiImplicitEuler;
        for j in 0..2 * n {
            let col = fxc.rb_mut().col_mut(j).as_slice_mut();
            let (src, jj) = if j < n {
                (&mb.ddq_dq.as_slice()[j * n..(j + 1) * n], j)
            } else {
                (&mb.ddq_dv.as_slice()[(j - n) * n..(j - n + 1) * n], j - n)
            };
            let (top, bottom) = col.split_at_mut(n);
            for i in 0..n {
                bottom[i] = dt * src[i];
                top[i] = if semi { dt2 * src[i] } else { 0.0 };
            }
            if j < n {
                top[jj] += 1.0;
            } else {
                bottom[jj] += 1.0;
                top[jj] += dt;
            }
        }
        for j in 0..n {
            let col = fuc.rb_mut().col_mut(j).as_slice_mut();
            let src = &mb.minv.as_slice()[j * n..(j + 1) * n];
            let (top, bottom) = col.split_at_mut(n);
            for i in 0..n {
                bottom[i] = dt * src[i];
                top[i] = if semi { dt2 * src[i] } else { 0.0 };
            }
        }
    }

    /// [`fill_jacobians`](Self::fill_jacobians) for any strides, entry by entry.
    fn fill_jacobians_indexed(&self, mb: &Data, mut fx: MatMut<'_, f64>, mut fu: MatMut<'_, f64>) {
        let (n, dt) = (self.nv(), self.dt);
        let (aq, av, minv) = (&mb.ddq_dq, &mb.ddq_dv, &mb.minv);
        // bottom block row: [Δt A_q, I + Δt A_v], f_u bottom Δt M⁻¹
        for j in 0..n {
            for i in 0..n {
                fx[(n + i, j)] = dt * aq[(i, j)];
                fx[(n + i, n + j)] = dt * av[(i, j)];
                fu[(n + i, j)] = dt * minv[(i, j)];
            }
            fx[(n + j, n + j)] += 1.0;
        }
        // top block row
        match self.integrator {
            Integrator::ExplicitEuler => {
                for j in 0..n {
                    for i in 0..n {
                        fx[(i, j)] = 0.0;
                        fx[(i, n + j)] = 0.0;
                        fu[(i, j)] = 0.0;
                    }
                    fx[(j, j)] = 1.0;
                    fx[(j, n + j)] = dt;
                }
            }
            Integrator::SemiImplicitEuler => {
                let dt2 = dt * dt;
                for j in 0..n {
                    for i in 0..n {
                        fx[(i, j)] = dt2 * aq[(i, j)];
                        fx[(i, n + j)] = dt2 * av[(i, j)];
                        fu[(i, j)] = dt2 * minv[(i, j)];
                    }
                    fx[(j, j)] += 1.0;
                    fx[(j, n + j)] += dt;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::*;
    use faer::Mat;
    use tompc_core::Dynamics;

    #[test]
    fn jacobians_through_slices_equal_the_indexed_ones() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../problems/assets/panda.urdf");
        let model = Arc::new(Model::from_urdf_file(path).expect("our Panda URDF"));
        let n = model.nv();
        let x: Vec<f64> = (0..2 * n).map(|i| 0.3 * (i as f64).sin() - 0.1).collect();
        let u: Vec<f64> = (0..n).map(|i| 2.0 * (i as f64 * 0.7).cos()).collect();
        for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
            let dynamics = RobotDynamics::new(model.clone(), 0.05, integrator).unwrap();
            let mut data = dynamics.create_data();
            let mut xn = vec![0.0; 2 * n];
            dynamics.calc(&mut data, &x, &u, &mut xn).unwrap();
            // contiguous columns: the slice path
            let (mut fx, mut fu) = (Mat::zeros(2 * n, 2 * n), Mat::zeros(2 * n, n));
            dynamics
                .calc_diff(&mut data, &x, &u, fx.as_mut(), fu.as_mut())
                .unwrap();
            // row-major views (transposed storage): the indexed path
            let (mut fx_t, mut fu_t) = (Mat::zeros(2 * n, 2 * n), Mat::zeros(n, 2 * n));
            dynamics
                .calc_diff(
                    &mut data,
                    &x,
                    &u,
                    fx_t.as_mut().transpose_mut(),
                    fu_t.as_mut().transpose_mut(),
                )
                .unwrap();
            for j in 0..2 * n {
                for i in 0..2 * n {
                    assert_eq!(fx[(i, j)].to_bits(), fx_t[(j, i)].to_bits(), "fx ({i},{j})");
                }
            }
            for j in 0..n {
                for i in 0..2 * n {
                    assert_eq!(fu[(i, j)].to_bits(), fu_t[(j, i)].to_bits(), "fu ({i},{j})");
                }
            }
            // identity blocks where the integrator puts them
            let dt = 0.05;
            for j in 0..n {
                assert!((fx[(n + j, n + j)] - 1.0).abs() < 0.5);
                let top_v = fx[(j, n + j)];
                match integrator {
                    Integrator::ExplicitEuler => assert_eq!(top_v, dt),
                    Integrator::SemiImplicitEuler => assert!((top_v - dt).abs() < 0.01),
                }
            }
        }
    }
}
