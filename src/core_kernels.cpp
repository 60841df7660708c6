// pkm-xval compiled reference core: the per-state pipeline (kinematics, dynamics, the batch loop)
// (see core.hpp for the layout of the core).

#include "core.hpp"

namespace pkm
{
  // Pinocchio's algorithms are called with Eigen::Ref arguments, the types of the wheel's
  // explicit instantiations (extern templates under PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION):
  // called with VectorXd they deduce other template arguments and were instantiated here
  // again, crba's world convention and rnea alone 1.4 GB of compiler memory and most of the
  // compile time of this TU.
  using CRef = Eigen::Ref<const Vec>;

  // data.oMi and data.J (world, at the origin) at w.q: what computeJointJacobians leaves
  // there, by the product of the placements with each joint's rotation about (or shift
  // along) its axis. Pinocchio's generic joint dispatch cost 4000 instructions per
  // evaluation of the 3UPS/UP, two fifths of a Newton step; this pass costs a third of that.
  // Other joint types (and pinocchio_passes) keep Pinocchio's.
  void Core::joint_jacobians(Work & w) const
  {
    Data & data = w.data;
    if (kin.empty() || w.pinocchio_kinematics)
    {
      pin::computeJointJacobians(model, data, CRef(w.q));
      return;
    }
    for (size_t i = 1; i < kin.size(); ++i)
    {
      const KinJoint & kj = kin[i];
      const SE3 & oMp = data.oMi[(size_t)kj.parent];
      M3 Ar;
      if (!kj.rot_id)
        Ar.noalias() = oMp.rotation() * kj.R;
      const M3 & A = kj.rot_id ? oMp.rotation() : Ar; // the joint frame at q = 0
      const V3 p = kj.pos_zero ? V3(oMp.translation()) : V3(oMp.rotation() * kj.p + oMp.translation());
      SE3 & oMi = data.oMi[i];
      auto col = data.J.col(kj.iv);
      const double qi = w.q[kj.iq];
      if (kj.type == 1)
      {
        const double c = std::cos(qi), sn = std::sin(qi);
        M3 & R = oMi.rotation();
        switch (kj.axis)
        {
        case 0:
          R.col(0) = A.col(0);
          R.col(1) = c * A.col(1) + sn * A.col(2);
          R.col(2) = c * A.col(2) - sn * A.col(1);
          break;
        case 1:
          R.col(0) = c * A.col(0) - sn * A.col(2);
          R.col(1) = A.col(1);
          R.col(2) = sn * A.col(0) + c * A.col(2);
          break;
        case 2:
          R.col(0) = c * A.col(0) + sn * A.col(1);
          R.col(1) = c * A.col(1) - sn * A.col(0);
          R.col(2) = A.col(2);
          break;
        default: // Rodrigues: c 1 + s [a]x + (1 - c) a a^T
        {
          M3 Rj = c * M3::Identity() + (1.0 - c) * kj.a * kj.a.transpose();
          Rj(0, 1) -= sn * kj.a[2];
          Rj(1, 0) += sn * kj.a[2];
          Rj(0, 2) += sn * kj.a[1];
          Rj(2, 0) -= sn * kj.a[1];
          Rj(1, 2) -= sn * kj.a[0];
          Rj(2, 1) += sn * kj.a[0];
          R.noalias() = A * Rj;
        }
        }
        oMi.translation() = p;
        const V3 wv = A * kj.a;
        col.head<3>() = cross(p, wv);
        col.tail<3>() = wv;
      }
      else
      {
        const V3 t = A * kj.a;
        oMi.rotation() = A;
        oMi.translation() = p + t * qi;
        col.head<3>() = t;
        col.tail<3>().setZero();
      }
    }
  }

  // ------------------------------------------------------------------ kinematics
  // kinematics._residual_and_jacobian: r = [c(q); t(q) - x], K = [J_c; J_t] (world).
  void Core::residual_and_jacobian(Work & w, const Vec & x) const
  {
    Data & data = w.data;
    joint_jacobians(w);
    w.K.setZero();
    for (const auto & c : closures)
    {
      if (!c.six) // point closure: translations and linear rows only
      {
        const V3 p1 = frame_point(data, c.f1), p2 = frame_point(data, c.f2);
        for (size_t i = 0; i < c.axes.size(); ++i)
          w.r[c.row0 + (int)i] = p1[c.axes[i]] - p2[c.axes[i]];
        add_point_rows(data, c.f1, p1, c.axes, c.row0, 1.0, w.K);
        add_point_rows(data, c.f2, p2, c.axes, c.row0, -1.0, w.K);
        continue;
      }
      const SE3 p1 = oMf(data, c.f1), p2 = oMf(data, c.f2);
      frame_jacobian(data, c.f1, w.Jf1);
      frame_jacobian(data, c.f2, w.Jf2);
      V6 res;
      res.head<3>() = p1.translation() - p2.translation();
      if (c.six)
        res.tail<3>() = p2.rotation() * pin::log3(M3(p2.rotation().transpose() * p1.rotation()));
      for (size_t i = 0; i < c.axes.size(); ++i)
      {
        const int ax = c.axes[i];
        w.r[c.row0 + (int)i] = res[ax];
        w.K.row(c.row0 + (int)i) = w.Jf1.row(ax) - w.Jf2.row(ax);
      }
    }
    if (!coord_v.empty())
    {
      for (int i = 0; i < nt; ++i)
      {
        w.r[nc + i] = w.q[coord_v[(size_t)i]] - x[i];
        w.K(nc + i, coord_v[(size_t)i]) = 1.0;
      }
    }
    else
    {
      const V3 pr = frame_point(data, ref_frame);
      for (int i = 0; i < nt; ++i)
        w.r[nc + i] = pr[ref_axes[(size_t)i]] - x[i];
      add_point_rows(data, ref_frame, pr, ref_axes, nc, 1.0, w.K);
    }
  }

  // kinematics._newton. Returns OK or ASSEMBLY; w.q, w.r, w.K and data.J/oMi at the solution.
  int Core::newton(Work & w, const Vec & x, int & iters, double & err) const
  {
    err = NaN;
    for (int it = 0; it < max_newton; ++it)
    {
      residual_and_jacobian(w, x);
      err = max_abs(w.r);
      if (err < pos_tol)
      {
        iters = it;
        return OK;
      }
      if (w.luN.factor(w.K))
      {
        w.dq = w.r;
        w.luN.solve_in_place(w.dq);
      }
      else // a singular iterate says nothing about the target: least squares
        w.dq = Eigen::JacobiSVD<Mat>(w.K, Eigen::ComputeThinU | Eigen::ComputeThinV).solve(w.r);
      // damped step: the tree can flip branches on a full step far from the solution
      const double step = max_abs(w.dq);
      if (step > 0.5)
        w.tmp_v = -w.dq * (0.5 / step);
      else
        w.tmp_v = -w.dq;
      integrate(w.q, w.tmp_v, w.qn);
      w.q = w.qn;
    }
    iters = max_newton;
    return ASSEMBLY;
  }

  // kinematics._drift: [Jdot_c qdot; Jdot_t qdot] at qddot = 0, from the accelerations
  // data.v, data.a of a pass at (q, qdot, qddot = 0) (computeAllTerms).
  void Core::drift(Work & w) const
  {
    // from the bodies' world spatial velocities and accelerations w.ov, w.oa (world_pass
    // or pinocchio_passes): each frame's classical acceleration is a few cross products
    for (const auto & c : closures)
    {
      V6 dd;
      dd.head<3>() = point_acceleration(w, c.f1) - point_acceleration(w, c.f2);
      dd.tail<3>() = w.oa[model.frames[(size_t)c.f1].parentJoint].angular()
                     - w.oa[model.frames[(size_t)c.f2].parentJoint].angular();
      for (size_t i = 0; i < c.axes.size(); ++i)
        w.drift[c.row0 + (int)i] = dd[c.axes[i]];
    }
    if (!coord_v.empty())
      w.drift.tail(nt).setZero();
    else
    {
      const V3 a = point_acceleration(w, ref_frame);
      for (int i = 0; i < nt; ++i)
        w.drift[nc + i] = a[ref_axes[(size_t)i]];
    }
  }

  // Classical acceleration (world axes) of a frame's origin p from its body's world
  // spatial velocity (v, w) and acceleration (a, alpha) at the world origin:
  // a_p = a + alpha x p + w x (v + w x p).
  V3 Core::point_acceleration(const Work & w, int fid) const
  {
    const auto j = model.frames[(size_t)fid].parentJoint;
    if (j == 0)
      return V3::Zero();
    const V3 p = frame_point(w.data, fid);
    const pin::Motion & v = w.ov[j];
    const pin::Motion & a = w.oa[j];
    const V3 om = v.angular();
    const V3 vp = v.linear() + cross(om, p);
    return a.linear() + cross(V3(a.angular()), p) + cross(om, vp);
  }

  // ------------------------------------------------------------------ dynamics
  // Everything velocity- and mass-dependent at (q, qdot, qddot = 0) in one pass over the
  // Newton solution's placements oMi and joint Jacobians data.J (world frame, at the
  // world origin), for trees whose joints have a motion subspace constant in their frame
  // (revolute, prismatic: no bias c_J): the bodies' spatial velocities and accelerations
  // ov_i = ov_p + J_i qdot_i, oa_i = oa_p + ov_i x J_i qdot_i; the subtree wrenches of
  // f_i = oI_i oa_i + ov_i x* (oI_i ov_i) summed without frame changes and C qdot = J^T f
  // (the RNEA without gravity); the composite inertias oYcrb_i, M_ji = J_j^T oYcrb_i J_i
  // for j supporting i (the world-convention CRBA) and g = J^T oYcrb_i (-gravity).
  // Pinocchio's rnea and crba compute the same with Pinocchio's spatial algebra used here,
  // but each recomputes the forward kinematics the Newton solve has just done (a fifth
  // of a state); pinocchio_passes() is that path, for other joint types.
  void Core::world_pass(Work & w) const
  {
    const Data & data = w.data;
    const size_t n = (size_t)model.njoints;
    w.ov[0].setZero();
    w.oa[0].setZero();
    for (size_t i = 1; i < n; ++i)
    {
      const pin::Motion mj = joint_motion(data, i, w.qdot);
      const size_t p = (size_t)model.parents[i];
      w.ov[i] = w.ov[p] + mj;
      w.oa[i] = w.oa[p] + w.ov[i].cross(mj);
      w.oY[i] = WorldInertia::of(data.oMi[i], model.inertias[i]);
      const pin::Force h = w.oY[i] * w.ov[i];
      w.of[i] = w.oY[i] * w.oa[i] + w.ov[i].cross(h);
    }
    w.M.setZero(nv, nv);
    const V3 ag = -model.gravity.linear(); // gravity as a base acceleration
    for (size_t i = n - 1; i > 0; --i) // children first: oY[i], of[i] are subtree totals here
    {
      const int iv = jv[i], nvj = jn[i];
      const WorldInertia & Yi = w.oY[i];
      V6 fg; // Y_i (a_g, 0) = (m a_g, h x a_g)
      fg.head<3>() = Yi.m * ag;
      fg.tail<3>() = Yi.h.cross(ag);
      const V6 fv = w.of[i].toVector();
      for (int a = 0; a < nvj; ++a)
      {
        const auto Ja = data.J.col(iv + a);
        w.nle[iv + a] = Ja.dot(fv);
        w.gq[iv + a] = Ja.dot(fg);
        const V6 Fa = (Yi * pin::Motion(V6(Ja))).toVector(); // column of the centroidal map
        for (int c : support_cols[i])
        {
          const double mc = data.J.col(c).dot(Fa);
          w.M(c, iv + a) = mc;
          w.M(iv + a, c) = mc;
        }
      }
      const size_t p = (size_t)model.parents[i];
      if (p > 0)
      {
        w.oY[p] += w.oY[i];
        w.of[p] += w.of[i];
      }
    }
    w.M.diagonal() += model.armature;
  }

  // The same quantities by Pinocchio's own passes: an RNEA without gravity at qddot = 0
  // (without gravity a_gf is the acceleration) and the world-convention CRBA.
  void Core::pinocchio_passes(Work & w) const
  {
    Data & data = w.data;
    pin::rnea(model0, data, CRef(w.q), CRef(w.qdot), CRef(w.zero));
    w.nle = data.tau; // C qdot
    for (int i = 1; i < model.njoints; ++i)
    {
      const SE3 & oMi = data.oMi[(size_t)i];
      w.ov[(size_t)i] = oMi.act(data.v[(size_t)i]);
      w.oa[(size_t)i] = oMi.act(data.a_gf[(size_t)i]);
      w.of[(size_t)i] = oMi.act(data.f[(size_t)i]);
    }
    pin::crba(model, data, CRef(w.q), pin::Convention::WORLD);
    for (int i = 1; i < model.njoints; ++i)
      w.oY[(size_t)i] = WorldInertia::of(SE3::Identity(), data.oYcrb[(size_t)i]);
    w.M = data.M;
    for (int j = 0; j < nv; ++j) // the CRBA fills the upper triangle
      for (int i = j + 1; i < nv; ++i)
        w.M(i, j) = w.M(j, i);
    w.gq = -data.Ag.topRows<3>().transpose().lazyProduct(model.gravity.linear());
  }

  // The wrench each joint transmits to its subtree at (q, qdot, qddot), world axes, about
  // the joint origin (what rnea with gravity leaves in data.f, rotated): the wrenches of
  // the RNEA at qddot = 0 without gravity plus, by linearity, the parts of qddot and
  // gravity. Body b of the subtree of joint i moves with A_b = sum_{j <= b} J_j qddot_j
  // (world, at the origin) and gravity acts as the base acceleration a_g = -g, so these
  // parts are oYcrb_i (A_i + a_g) + sum_{j in subtree(i), j != i} oYcrb_j J_j qddot_j,
  // with the composite inertias oYcrb (world_pass, or the world-convention CRBA).
  void Core::tree_wrenches(Work & w, bool gravity) const
  {
    const Data & data = w.data;
    const size_t n = (size_t)model.njoints;
    w.Aq[0].setZero();
    if (gravity)
      w.Aq[0].linear(-model.gravity.linear());
    for (size_t i = 1; i < n; ++i)
    {
      const pin::Motion m = joint_motion(data, i, w.qddot);
      w.Aq[i] = w.Aq[(size_t)model.parents[i]] + m;
      w.Own[i] = w.oY[i] * m;
      w.Sq[i].setZero();
    }
    for (size_t i = n - 1; i > 0; --i)
    {
      const size_t p = (size_t)model.parents[i];
      if (p > 0)
        w.Sq[p] += w.Sq[i] + w.Own[i];
    }
    for (int j = 0; j < nj; ++j)
    {
      const size_t i = (size_t)j + 1;
      const pin::Force f = w.of[i] + w.oY[i] * w.Aq[i] + w.Sq[i]; // about the world origin
      w.O[(size_t)j] = data.oMi[i].translation();
      w.F0[(size_t)j] = f.linear();
      w.M0[(size_t)j] = f.angular() - cross(w.O[(size_t)j], f.linear());
    }
  }

  // Dynamics._internal_wrenches: joint reactions = tree wrenches minus the applied
  // forces of the subtree (closure forces, spherical-friction couples, wrench).
  void Core::internal_wrenches(Work & w, const double * lam, const Options & o) const
  {
    const size_t n_app = app_frames.size();
    for (size_t a = 0; a < n_app; ++a)
    {
      w.Wf[a].setZero();
      w.Wc[a].setZero();
    }
    for (size_t k = 0; k < closures.size(); ++k)
    {
      const auto & c = closures[k];
      for (size_t i = 0; i < c.axes.size(); ++i)
      {
        const int ax = c.axes[i];
        const double l = lam[c.row0 + (int)i];
        (ax < 3 ? w.Wf[2 * k] : w.Wc[2 * k])[ax % 3] = l;
        (ax < 3 ? w.Wf[2 * k + 1] : w.Wc[2 * k + 1])[ax % 3] = -l;
      }
    }
    if (w.has_wk)
    {
      w.Wf[n_app - 1] = w.wk.head<3>();
      w.Wc[n_app - 1] = w.wk.tail<3>();
    }
    for (size_t k = 0; k < closures.size(); ++k)
      if (w.sph_set[k])
      {
        w.Wc[2 * k] += w.sph[k];
        w.Wc[2 * k + 1] -= w.sph[k];
      }
    for (size_t a = 0; a < n_app; ++a) // moment about the world origin of each application
      w.PF[a] = cross(w.P[a], w.Wf[a]) + w.Wc[a];
    for (int j = 0; j < nj; ++j)
    {
      V3 Fs = V3::Zero(), Ms = V3::Zero();
      for (size_t a = 0; a < n_app; ++a)
      {
        const double e = incidence(j, (Eigen::Index)a);
        if (e != 0.0) // incidence is 0/1: skipping zeros changes no bit
        {
          Fs += e * w.Wf[a];
          Ms += e * w.PF[a];
        }
      }
      w.Fj[(size_t)j] = w.F0[(size_t)j] - Fs;
      w.Mj[(size_t)j] = w.M0[(size_t)j] - (Ms - cross(w.O[(size_t)j], Fs));
    }
  }

  // Dynamics._friction: generalised friction (Eqs. 28-30) and spherical couples.
  void Core::friction_terms(Work & w, const double * lam, const Options & o, Vec & tau) const
  {
    tau.setZero();
    std::fill(w.sph_set.begin(), w.sph_set.end(), 0);
    for (size_t e = 0; e < fric.size(); ++e)
    {
      const Friction & el = fric[e];
      if (el.type == REVOLUTE_PAIR)
      {
        Eigen::Vector2d wv(w.qdot[el.iv[0]], w.qdot[el.iv[1]]);
        const double reaction = w.Fj[(size_t)el.reaction].norm();
        const Eigen::Vector2d R(el.radii[0], el.radii[1]);
        const Eigen::Vector2d dir = unit(wv, o.smooth, o.zero_rate);
        Eigen::Vector2d mom;
        for (int i = 0; i < 2; ++i)
          mom[i] = R[i] * (el.mu_v * R[i] * wv[i] + el.mu_c * reaction * dir[i]); // Eq. (28)
        tau[el.iv[0]] -= mom[0];
        tau[el.iv[1]] -= mom[1];
        w.power[e] = -mom.dot(wv);
      }
      else if (el.type == SPHERICAL)
      {
        const size_t k = (size_t)el.closure;
        const Closure & c = closures[k];
        const Mat3x & J1 = w.sJ1[e];
        const Mat3x & Jd = w.sJd[e];
        V3 wr, w1;
        wr = Jd.lazyProduct(w.qdot);
        w1 = J1.lazyProduct(w.qdot);
        const V3 w_world = el.relative ? wr : w1;
        const M3 & R1 = w.sR1[e];
        const V3 wl = R1.transpose() * w_world; // components on the link1 axes
        V6 full = V6::Zero();
        for (size_t i = 0; i < c.axes.size(); ++i)
          full[c.axes[i]] = lam[c.row0 + (int)i];
        const double reaction = full.head<3>().norm();
        const V3 dir = unit(wl, o.smooth, o.zero_rate);
        V3 mom_l;
        for (int i = 0; i < 3; ++i)
          mom_l[i] = -el.radii[(size_t)i] * (el.mu_v * el.radii[(size_t)i] * wl[i] + el.mu_c * reaction * dir[i]); // Eq. (29)
        const V3 mom = R1 * mom_l; // couple on link1 (world); link2 gets -mom
        tau += Jd.transpose().lazyProduct(mom);
        w.sph[k] = mom;
        w.sph_set[k] = 1;
        w.power[e] = mom.dot(wr);
      }
      else // ball screw, Eq. (30)
      {
        const int iv = el.iv[0];
        const V3 & ax = w.pe[e];
        const V3 & f = w.Fj[(size_t)el.reaction];
        const double normal = (f - f.dot(ax) * ax).norm();
        const double rate = w.qdot[iv];
        double sgn;
        if (o.smooth > 0)
          sgn = rate / std::sqrt(rate * rate + o.smooth * o.smooth);
        else
          sgn = std::abs(rate) > o.zero_rate ? (rate > 0 ? 1.0 : (rate < 0 ? -1.0 : 0.0)) : 0.0;
        const double ff = el.mu_v * rate + el.mu_c * normal * sgn;
        tau[iv] -= ff;
        w.power[e] = -ff * rate;
      }
    }
  }

  void Core::nan_row(const Options & o, const Out & out, size_t k) const
  {
    auto fill = [](double * p, size_t k, size_t n) {
      if (p)
        std::fill(p + k * n, p + (k + 1) * n, NaN);
    };
    const size_t nvs = (size_t)nv, nts = (size_t)nt, njs = (size_t)nj;
    fill(out.q, k, nvs);
    fill(out.qdot, k, nvs);
    fill(out.qddot, k, nvs);
    fill(out.xddot, k, nts);
    fill(out.gamma, k, nvs);
    fill(out.G, k, nvs * nts);
    fill(out.J, k, nts * nts);
    fill(out.cond_K, k, 1);
    fill(out.residual, k, 1);
    fill(out.F, k, (size_t)na);
    fill(out.lam, k, (size_t)nc);
    fill(out.tau_f, k, nvs);
    fill(out.jforce, k, njs * 3);
    fill(out.jmoment, k, njs * 3);
    fill(out.fric_change, k, 1);
    fill(out.power, k, fric.size());
    fill(out.M_red, k, nts * nts);
    fill(out.M_CI, k, nts * nts);
    fill(out.A_task, k, nts * nts);
    fill(out.h, k, nts);
    fill(out.g, k, nts);
    fill(out.lam_ci, k, nts);
    fill(out.MCI, k, nts);
    fill(out.ang_J, k, o.ang_frames.size() * 3 * nts);
    fill(out.ang_a, k, o.ang_frames.size() * 3);
    fill(out.pt_J, k, o.pt_frames.size() * 3 * nts);
    fill(out.pt_a, k, o.pt_frames.size() * 3);
    fill(out.rot, k, o.rot_frames.size() * 9);
    fill(out.sol_M, k, nts * nvs);
    fill(out.sol_C, k, nvs);
    fill(out.sol_G, k, nvs);
    fill(out.sol_nof, k, nvs);
    if (out.newton)
      out.newton[k] = -1;
    if (out.fric_it)
      out.fric_it[k] = -1;
  }

  // One state: solve_state + kinematics + inverse + reduced (+ term split).
  // The right-hand side of the inverse dynamics at the state's qddot: the RNEA with
  // gravity by linearity, C qdot + g + M qddot (b0raw), minus the external wrench and the
  // extra generalised forces, plus the joint springs' and dampers' -tau_p (b0).
  void Core::rnea_rhs(Work & w, const Options & o, size_t k) const
  {
    w.b0 = w.nle;
    if (o.gravity)
      w.b0 += w.gq;
    mul_M(w.M, w.qddot.data(), w.b0.data(), true);
    w.b0raw = w.b0;
    if (w.has_wk)
      w.b0 -= w.Jref.transpose().lazyProduct(w.wk);
    if (o.tau_extra)
      w.b0 -= CMapVec(o.tau_extra + k * (size_t)nv, nv);
    for (size_t j = 0; j < o.spring_k.size(); ++j) // joint springs and dampers, forces of the state
      w.b0[(int)j] += o.spring_k[j] * (w.q[(int)j] - o.spring_ref[j]) + o.damping[j] * w.qdot[(int)j];
  }

  // Idle DOFs (pinmodel.idle.solve_idle): the last n_idle task coordinates s are also the
  // last n_idle actuated joints, and their generalised force F_s must vanish. F is affine
  // in xddot, F = B xddot + F(xddot = 0) with B = J^-T G^T M G (the rows of A^-1 for F are
  // (G J^-1)^T), so with sddot = 0 first, sddot solves B_ss sddot = -F_s by least squares
  // (an SVD cut at eps * n_idle of the largest singular value, numpy's lstsq rule: a
  // massless idle DOF gets the minimum-norm acceleration, which no force depends on).
  // xddot and qddot are then those of the dynamics. Friction is not modelled on idle DOFs:
  // the solve is at the friction-free forces.
  void Core::idle_accelerations(Work & w, const Options & o, size_t k) const
  {
    const int ni = o.n_idle, s0 = nt - ni, a0 = na - ni;
    w.xdd.tail(ni).setZero();
    w.qddot = w.gamma;
    mul(w.G, w.xdd, w.qddot, true);
    rnea_rhs(w, o, k);
    w.Fs.noalias() = w.Ainv.middleRows(a0, ni) * w.b0;
    w.MGs.resize(nv, ni);
    for (int t = 0; t < ni; ++t)
      mul_M(w.M, w.G.col(s0 + t).data(), w.MGs.col(t).data(), false);
    w.Bss.noalias() = w.Ainv.middleRows(a0, ni) * w.MGs;
    Eigen::JacobiSVD<Mat> svd(w.Bss, Eigen::ComputeFullU | Eigen::ComputeFullV);
    svd.setThreshold(std::numeric_limits<double>::epsilon() * ni);
    w.sdd = -svd.solve(w.Fs);
    w.xdd.tail(ni) = w.sdd;
    w.qddot.noalias() += w.G.rightCols(ni) * w.sdd;
  }

  int32_t Core::solve_one(Work & w, const double * xp, const double * xdp, const double * xddp,
                          const Options & o, const Out & out, size_t k, int32_t & detail, double & value) const
  {
    Data & data = w.data;
    w.x = CMapVec(xp, nt);
    w.xd = CMapVec(xdp, nt);
    w.xdd = CMapVec(xddp, nt);
    const Vec & x = w.x;
    w.has_wk = o.has_wrench || o.wrenches != nullptr;
    w.wk = o.wrenches ? V6(Eigen::Map<const V6>(o.wrenches + 6 * k)) : o.wrench;

    // ---- start of Newton (compare.models.reference_batch's rule for "path")
    bool predicted = false;
    const bool path = o.warm == 0 || o.warm == 3;
    if (path && w.has_prev && max_abs(x - w.prev_x) < o.near)
    {
      w.dx = x - w.prev_x;
      mul(w.prev_G, w.dx, w.tmp_v); // first order: q + G dx
      const double dd = w.has_prev2 ? w.prev_dx.squaredNorm() : 0.0;
      if (o.predictor >= 2 && dd > 0.0)
      {
        // second order along the path: the change of G over the previous step gives the
        // curvature term 1/2 H[dx, dx] ~ 1/2 c (G_1 - G_0) dx, c = dx . dx_0 / |dx_0|^2
        const double c = 0.5 * w.dx.dot(w.prev_dx) / dd;
        w.GJ.noalias() = w.prev_G - w.prev_G0; // scratch (nv x nt)
        mul(w.GJ, w.dx, w.tmp_v, true, c);
      }
      integrate(w.prev_q, w.tmp_v, w.qn);
      w.q = w.qn;
      predicted = true;
    }
    else if (o.warm == 3 && !w.cache_x.empty())
    {
      // random states: first-order prediction from the nearest state solved so far
      size_t best = 0;
      double bd = Inf;
      for (size_t i = 0; i < w.cache_x.size(); ++i)
      {
        const double * ci = w.cache_x[i].data();
        double d = 0.0;
        for (int a = 0; a < nt; ++a)
          d += (x[a] - ci[a]) * (x[a] - ci[a]);
        if (d < bd)
        {
          bd = d;
          best = i;
        }
      }
      w.dx = x - w.cache_x[best];
      mul(w.cache_G[best], w.dx, w.tmp_v);
      integrate(w.cache_q[best], w.tmp_v, w.qn);
      w.q = w.qn;
    }
    else if (o.warm != 2 && w.has_prev)
      w.q = w.prev_q;
    else
      w.q = q_home;

    int iters = 0;
    double err = NaN;
    if (newton(w, x, iters, err) != OK)
    {
      value = err;
      return ASSEMBLY;
    }
    if (out.newton)
      out.newton[k] = iters;

    // ---- limits (kinematics.check_limits), placements at the solution
    if (o.check)
    {
      for (size_t i = 0; i < cones.size(); ++i)
      {
        const Cone & cn = cones[i];
        const V3 a1 = data.oMi[(size_t)cn.j1].rotation() * cn.b1;
        const V3 a2 = data.oMi[(size_t)cn.j2].rotation() * cn.b2;
        const double cs = a1.dot(a2);
        if (cs < cn.cos_max)
        {
          detail = (int32_t)i;
          value = std::acos(std::max(-1.0, std::min(1.0, cs)));
          return CONE_LIMIT;
        }
      }
      for (size_t i = 0; i < jlims.size(); ++i)
      {
        const double qi = w.q[jlims[i].iv];
        if (!(jlims[i].lo <= qi && qi <= jlims[i].hi))
        {
          detail = (int32_t)i;
          value = qi;
          return JOINT_LIMIT;
        }
      }
      for (int i = 0; i < nq; ++i)
        if (w.q[i] < q_lower[i] || w.q[i] > q_upper[i])
        {
          detail = i;
          value = w.q[i];
          return URDF_LIMIT;
        }
    }

    // ---- G, J and their conditioning
    const double cond = cond1(w.K, w.luK, w.Kinv);
    if (!(cond < numeric_cond))
    {
      value = cond;
      return SINGULAR_K;
    }
    w.G = w.Kinv.rightCols(nt);
    for (int i = 0; i < nt; ++i)
      w.J.row(i) = w.G.row(act_v[(size_t)i]);
    const double cj = cond1(w.J, w.luJ, w.Jinv);
    if (!(cj < sing_cond))
    {
      value = cj;
      return SINGULAR_J;
    }

    // ---- everything that needs data.J at q, before the velocity passes
    if (w.has_wk)
    {
      frame_jacobian(data, ref_frame, w.Jf1);
      w.Jref = w.Jf1;
    }
    for (size_t e = 0; o.friction && e < fric.size(); ++e) // read by friction_terms only
    {
      const Friction & el = fric[e];
      if (el.type == SPHERICAL)
      {
        angular_rows(data, el.b1, w.sJ1[e]);
        angular_rows(data, el.b2, w.sJd[e]);
        w.sJd[e] = w.sJ1[e] - w.sJd[e];
        w.sR1[e] = frame_rotation(data, el.b1);
      }
      else if (el.type == PRISMATIC)
        w.pe[e] = data.J.col(el.iv[0]).head<3>();
    }
    for (size_t a = 0; a < app_frames.size(); ++a)
      w.P[a] = frame_point(data, app_frames[a]);
    const size_t nts = (size_t)nt, nvs = (size_t)nv;
    const size_t nang = o.ang_frames.size(), npt = o.pt_frames.size();
    // J_omega G (angular frames) and J_p G (point frames), (3 x nt) row-major, for every
    // body at once: Phi_j = Phi_parent + J_c G_c over joint j's own columns c (6 x nt,
    // world, at the origin); a frame on body j reads Phi_j's angular rows, or its linear
    // rows plus the angular ones x p at the frame's point p
    w.kp.resize(nang + npt);
    const double * Gp = w.G.data();
    const size_t blk = 6 * nts;
    if (nang + npt > 0)
    {
      w.Phi.resize((size_t)model.njoints * blk);
      std::fill(w.Phi.begin(), w.Phi.begin() + (std::ptrdiff_t)blk, 0.0);
      for (int j = 1; j < model.njoints; ++j)
      {
        double * P = w.Phi.data() + (size_t)j * blk;
        const double * Pp = w.Phi.data() + (size_t)model.parents[(size_t)j] * blk;
        std::copy(Pp, Pp + blk, P);
        for (int c = jv[(size_t)j]; c < jv[(size_t)j] + jn[(size_t)j]; ++c)
        {
          const double * Jc = data.J.col(c).data();
          for (size_t t = 0; t < nts; ++t)
          {
            const double g = Gp[(size_t)c + t * nvs];
            for (size_t r = 0; r < 6; ++r)
              P[t * 6 + r] += Jc[r] * g;
          }
        }
      }
    }
    for (size_t i = 0; i < nang + npt; ++i)
    {
      const bool ang = i < nang;
      const int fid = ang ? o.ang_frames[i] : o.pt_frames[i - nang];
      const V3 pf = ang ? V3::Zero() : frame_point(data, fid);
      w.kp[i] = pf;
      double * dst = ang ? out.ang_J + (k * nang + i) * 3 * nts : out.pt_J + (k * npt + i - nang) * 3 * nts;
      const double * P = w.Phi.data() + (size_t)model.frames[(size_t)fid].parentJoint * blk;
      for (size_t t = 0; t < nts; ++t)
      {
        const double * c = P + t * 6; // (v, w) of task coordinate t
        if (ang)
          for (size_t r = 0; r < 3; ++r)
            dst[r * nts + t] = c[3 + r];
        else
        {
          dst[t] = c[0] + (c[4] * pf[2] - c[5] * pf[1]);
          dst[nts + t] = c[1] + (c[5] * pf[0] - c[3] * pf[2]);
          dst[2 * nts + t] = c[2] + (c[3] * pf[1] - c[4] * pf[0]);
        }
      }
    }
    for (size_t i = 0; i < o.rot_frames.size(); ++i)
      MapRow(out.rot + (k * o.rot_frames.size() + i) * 9, 3, 3) = frame_rotation(data, o.rot_frames[i]);

    // ---- rates and accelerations
    mul(w.G, w.xd, w.qdot);
    if (world_ok && !o.pinocchio_passes)
      world_pass(w);
    else
      pinocchio_passes(w);
    drift(w);
    mul(w.Kinv, w.drift, w.gamma, false, -1.0);
    w.qddot = w.gamma;
    mul(w.G, w.xdd, w.qddot, true);
    // frame accelerations at qddot = gamma (vdot_A = 0): the qddot = 0 ones plus J gamma,
    // the body motions J gamma summed down the tree as Phi above
    if (nang + npt > 0)
    {
      w.Gam.resize((size_t)model.njoints);
      w.Gam[0].setZero();
      for (int j = 1; j < model.njoints; ++j)
        w.Gam[(size_t)j] = w.Gam[(size_t)model.parents[(size_t)j]] + joint_motion(data, (size_t)j, w.gamma).toVector();
    }
    for (size_t i = 0; i < nang + npt; ++i)
    {
      const bool ang = i < nang;
      const int fid = ang ? o.ang_frames[i] : o.pt_frames[i - nang];
      const auto j = model.frames[(size_t)fid].parentJoint;
      const V6 & g = w.Gam[j];
      const V3 gw = g.tail<3>();
      if (ang)
        MapVec(out.ang_a + (k * nang + i) * 3, 3) = (j == 0 ? V3::Zero() : V3(w.oa[j].angular())) + gw;
      else
        MapVec(out.pt_a + (k * npt + i - nang) * 3, 3) = point_acceleration(w, fid)
                                                         + (V3(g.head<3>()) + cross(gw, w.kp[i]));
    }

    // ---- inverse dynamics: A [F; lambda] = rnea - tau_f - J_ref^T w, A = [S^T J_c^T]
    // A^-1 from K^-1 = [K_c | G] and J^-1 instead of a third inversion: J_c G = 0,
    // J_c K_c = I and J = S G give A^-T = [G J^-1 | K_c - G J^-1 (S K_c)]
    mul(w.G, w.Jinv, w.GJ);
    for (int i = 0; i < na; ++i)
      w.SKc.row(i) = w.Kinv.row(act_v[(size_t)i]).head(nc);
    w.X2 = w.Kinv.leftCols(nc);
    gemm(w.GJ.data(), w.SKc.data(), w.X2.data(), nv, na, nc, nv, na, nv, true, -1.0);
    w.Ainv.topRows(na) = w.GJ.transpose();
    w.Ainv.bottomRows(nc) = w.X2.transpose();
    double normA = 1.0; // columns of S: a single 1; columns of J_c^T: rows of J_c
    for (int r = 0; r < nc; ++r)
    {
      double sr = 0.0;
      for (int j = 0; j < nv; ++j)
        sr += std::abs(w.K(r, j));
      normA = std::isnan(sr) ? NaN : std::max(normA, sr);
    }
    const double condA = normA * norm1(w.Ainv);
    if (!(condA < numeric_cond))
    {
      value = condA;
      return SINGULAR_A;
    }
    if (o.n_idle > 0)
      idle_accelerations(w, o, k);
    rnea_rhs(w, o, k);
    tree_wrenches(w, o.gravity);
    mul(w.Ainv, w.b0, w.sol);
    if (out.sol_nof)
      MapVec(out.sol_nof + k * nvs, nv) = w.sol;
    w.tau_f.setZero();
    std::fill(w.sph_set.begin(), w.sph_set.end(), 0);
    std::fill(w.power.begin(), w.power.end(), 0.0);
    internal_wrenches(w, w.sol.data() + na, o);
    int it = 0;
    double change = 0.0;
    if (o.friction && !fric.empty())
    {
      bool converged = false;
      for (it = 1; it <= o.fmax; ++it)
      {
        friction_terms(w, w.sol.data() + na, o, w.tau_f);
        w.tmp_v = w.b0 - w.tau_f;
        mul(w.Ainv, w.tmp_v, w.sol_new);
        change = max_abs(w.sol_new.head(na) - w.sol.head(na)) / std::max(1.0, max_abs(w.sol_new.head(na)));
        w.sol = w.sol_new;
        internal_wrenches(w, w.sol.data() + na, o);
        if (change <= o.ftol)
        {
          friction_terms(w, w.sol.data() + na, o, w.tau_f);
          converged = true;
          break;
        }
      }
      if (!converged)
      {
        value = change;
        return FRICTION_DIVERGED;
      }
    }

    // ---- reduced terms (Dynamics.reduced, ReducedTerms.build)
    if (o.reduced || o.decompose)
    {
      w.MG.resize(nv, nt);
      for (int t = 0; t < nt; ++t)
        mul_M(w.M, w.G.col(t).data(), w.MG.col(t).data(), false);
      // M gamma + c (velocity products, no gravity) by linearity of the RNEA above,
      // rnea = M G xddot + (M gamma + c) + g. The Python reference's c = rnea(q, qdot, 0)
      // - g carries the same rounding (of the size of g)
      w.tmp_v2 = w.b0raw;
      if (o.gravity)
        w.tmp_v2 -= w.gq;
      mul(w.MG, w.xdd, w.tmp_v2, true, -1.0);
      mul_tn(w.G, w.MG, w.T1);
      w.M_red = 0.5 * (w.T1 + w.T1.transpose());
      mul_tn(w.Jinv, w.M_red, w.T2); // J^-T M_red
      mul(w.T2, w.Jinv, w.T1);
      w.M_CI = 0.5 * (w.T1 + w.T1.transpose());
      if (o.reduced)
      {
        MapRow(out.M_red + k * nts * nts, nt, nt) = w.M_red;
        MapRow(out.M_CI + k * nts * nts, nt, nt) = w.M_CI;
        MapRow(out.A_task + k * nts * nts, nt, nt) = w.T2;
        MapVec hk(out.h + k * nts, nt), gk(out.g + k * nts, nt);
        mul_tn(w.G, w.tmp_v2, hk);
        mul_tn(w.G, w.gq, gk);
        for (int i = 0; i < nt; ++i) // Eq. (33)
        {
          const double dg = std::abs(w.M_CI(i, i));
          double s = 0.0;
          for (int j = 0; j < nt; ++j)
            s += std::abs(w.M_CI(i, j));
          const double l = (s - dg) / (2.0 * dg);
          out.lam_ci[k * nts + (size_t)i] = l;
          out.MCI[k * nts + (size_t)i] = std::log1p(l);
        }
      }
      if (o.decompose) // linearity in (vdot_A, velocity products, gravity)
      {
        // (nt, nv) row-major is the column-major nv x nt matrix Ainv MG
        gemm(w.Ainv.data(), w.MG.data(), out.sol_M + k * nts * nvs, nv, nv, nt, nv, nv, nv);
        MapVec ck(out.sol_C + k * nvs, nv), gk(out.sol_G + k * nvs, nv);
        mul(w.Ainv, w.tmp_v2, ck);
        mul(w.Ainv, w.gq, gk);
      }
    }

    // ---- outputs
    if (out.xddot)
      MapVec(out.xddot + k * nts, nt) = w.xdd;
    MapVec(out.q + k * nvs, nv) = w.q;
    MapVec(out.qdot + k * nvs, nv) = w.qdot;
    MapVec(out.qddot + k * nvs, nv) = w.qddot;
    MapVec(out.gamma + k * nvs, nv) = w.gamma;
    MapRow(out.G + k * nvs * nts, nv, nt) = w.G;
    MapRow(out.J + k * nts * nts, nt, nt) = w.J;
    out.cond_K[k] = cond;
    out.residual[k] = max_abs(w.r.head(nc));
    MapVec(out.F + k * (size_t)na, na) = w.sol.head(na);
    MapVec(out.lam + k * (size_t)nc, nc) = w.sol.tail(nc);
    MapVec(out.tau_f + k * nvs, nv) = w.tau_f;
    for (int j = 0; j < nj; ++j)
    {
      MapVec(out.jforce + (k * (size_t)nj + (size_t)j) * 3, 3) = w.Fj[(size_t)j];
      MapVec(out.jmoment + (k * (size_t)nj + (size_t)j) * 3, 3) = w.Mj[(size_t)j];
    }
    out.fric_it[k] = it;
    out.fric_change[k] = change;
    for (size_t e = 0; e < fric.size(); ++e)
      out.power[k * fric.size() + e] = w.power[e];

    // ---- warm start of the next state
    w.has_prev2 = predicted;
    if (predicted)
    {
      w.prev_dx = w.dx;
      w.prev_G0 = w.prev_G;
    }
    w.has_prev = true;
    w.prev_q = w.q;
    w.prev_x = x;
    w.prev_G = w.G;
    if (o.warm == 3) // ring buffer of solved states for the nearest-state start
    {
      if (w.cache_x.size() < CACHE)
      {
        w.cache_x.push_back(x);
        w.cache_q.push_back(w.q);
        w.cache_G.push_back(w.G);
      }
      else
      {
        w.cache_x[w.cache_next] = x;
        w.cache_q[w.cache_next] = w.q;
        w.cache_G[w.cache_next] = w.G;
      }
      w.cache_next = (w.cache_next + 1) % CACHE;
    }
    return OK;
  }

  void Core::run(const double * X, const double * XD, const double * XDD, size_t n0, size_t n1,
                 const Options & o, const Out & out) const
  {
    Work w(model);
    w.luN.bf = w.luK.bf = kform.active && !o.dense_lu ? &kform : nullptr;
    w.pinocchio_kinematics = o.pinocchio_passes;
    w.q = q_home;
    w.r.resize(nv);
    w.dq.resize(nv);
    w.drift.resize(nv);
    w.zero = Vec::Zero(nv);
    w.tau_f = Vec::Zero(nv);
    w.qn.resize(nq);
    w.K.resize(nv, nv);
    w.J.resize(nt, nt);
    w.Ainv.resize(nv, nv);
    w.SKc.resize(na, nc);
    w.Jf1 = Mat6x::Zero(6, nv);
    w.Jf2 = Mat6x::Zero(6, nv);
    w.sJ1.assign(fric.size(), Mat3x());
    w.sJd.assign(fric.size(), Mat3x());
    w.sR1.assign(fric.size(), M3::Identity());
    w.pe.assign(fric.size(), V3::Zero());
    w.power.assign(fric.size(), 0.0);
    w.P.assign(app_frames.size(), V3::Zero());
    w.Wf.assign(app_frames.size(), V3::Zero());
    w.Wc.assign(app_frames.size(), V3::Zero());
    w.PF.assign(app_frames.size(), V3::Zero());
    w.O.assign((size_t)nj, V3::Zero());
    w.F0 = w.M0 = w.Fj = w.Mj = w.O;
    w.sph.assign(closures.size(), V3::Zero());
    w.Aq.assign((size_t)model.njoints, pin::Motion::Zero());
    w.ov = w.oa = w.Aq;
    w.of.assign((size_t)model.njoints, pin::Force::Zero());
    w.oY.assign((size_t)model.njoints, WorldInertia());
    w.nle = Vec::Zero(nv);
    w.gq = Vec::Zero(nv);
    w.M = Mat::Zero(nv, nv);
    w.Own.assign((size_t)model.njoints, pin::Force::Zero());
    w.Sq = w.Own;
    w.sph_set.assign(closures.size(), 0);
    const size_t nts = (size_t)nt;
    bool stopped = false;
    for (size_t pos = n0; pos < n1; ++pos)
    {
      const size_t k = o.order.empty() ? pos : (size_t)o.order[pos];
      if (!o.order.empty() && pos + 1 < n1)
      {
        // out of order, the next state's output rows are far from this one's: ask for their
        // cache lines now (for writing), a state's time (~8 us) before they are written,
        // instead of waiting for each line at its first write. A hint: no result changes.
        const size_t kn = (size_t)o.order[pos + 1];
        for (const auto & r : out.rows)
        {
          const uintptr_t first = (uintptr_t)(r.first + kn * r.second), last = first + r.second - 1;
          for (uintptr_t line = first & ~(uintptr_t)63; line <= last; line += 64)
            __builtin_prefetch((const void *)line, 1, 3);
        }
      }
      if (stopped)
      {
        out.status[k] = NOT_EVALUATED;
        out.detail[k] = 0;
        out.value[k] = NaN;
        nan_row(o, out, k);
        continue;
      }
      int32_t detail = 0;
      double value = NaN;
      int32_t st;
      try
      {
        st = solve_one(w, X + k * nts, XD + k * nts, XDD + k * nts, o, out, k, detail, value);
      }
      catch (const std::exception &)
      {
        st = ASSEMBLY; // Pinocchio threw on a degenerate iterate: the closures do not assemble
        value = NaN;
      }
      out.status[k] = st;
      out.detail[k] = detail;
      out.value[k] = st == OK ? 0.0 : value;
      if (st != OK)
      {
        nan_row(o, out, k);
        if (o.stop_on_error)
          stopped = true;
      }
    }
  }

} // namespace pkm
