// pkm-xval compiled reference core: construction of a Core from the URDF and the description
// (see core.hpp for the layout of the core).

#include <pinocchio/parsers/urdf.hpp>

#include "core.hpp"

namespace pkm
{

  // ------------------------------------------------------------------ construction
  template<class T>
  T get(const py::dict & d, const char * key)
  {
    if (!d.contains(key))
      throw std::invalid_argument(std::string("compiled core description lacks key '") + key + "'");
    return d[key].cast<T>();
  }

  Core::Core(const std::string & urdf, const py::dict & d)
  {
    pin::urdf::buildModelFromXML(urdf, model);
    // the description must be the same tree as the Python model's: same joints, same
    // placements and inertias (both parsed by the same library from the same text)
    const auto names = get<std::vector<std::string>>(d, "joint_names");
    if (names.size() != model.names.size())
      throw std::runtime_error("compiled core: joint count differs from the Python model");
    for (size_t j = 0; j < names.size(); ++j)
      if (names[j] != model.names[j])
        throw std::runtime_error("compiled core: joint '" + model.names[j] + "' differs from '" + names[j] + "'");
    const auto placements = get<std::vector<std::vector<double>>>(d, "joint_placements");
    const auto inertias = get<std::vector<std::vector<double>>>(d, "inertias");
    for (size_t j = 0; j < names.size(); ++j)
    {
      Eigen::Matrix4d H = model.jointPlacements[j].toHomogeneousMatrix();
      const Eigen::Matrix<double, 10, 1> pi = model.inertias[j].toDynamicParameters();
      for (int a = 0; a < 16; ++a)
        if (H(a / 4, a % 4) != placements[j][(size_t)a])
          throw std::runtime_error("compiled core: placement of joint '" + names[j] + "' differs");
      for (int a = 0; a < 10; ++a)
        if (pi[a] != inertias[j][(size_t)a])
          throw std::runtime_error("compiled core: inertia of joint '" + names[j] + "' differs");
    }
    // frames: the parsed ones must equal the Python model's, the rest (closure points,
    // reference point, centroids, link frames) are added with the same placements
    const auto frames = get<py::list>(d, "frames");
    const size_t n_parsed = model.frames.size();
    if (frames.size() < n_parsed)
      throw std::runtime_error("compiled core: the Python model has fewer frames than the parsed URDF");
    for (size_t i = 0; i < frames.size(); ++i)
    {
      auto t = frames[i].cast<py::tuple>();
      const auto name = t[0].cast<std::string>();
      const auto joint = t[1].cast<int>();
      const auto parent = t[2].cast<int>();
      const auto H = t[3].cast<std::vector<double>>();
      M3 R;
      V3 p;
      for (int a = 0; a < 3; ++a)
      {
        for (int b = 0; b < 3; ++b)
          R(a, b) = H[(size_t)(4 * a + b)];
        p[a] = H[(size_t)(4 * a + 3)];
      }
      if (i < n_parsed)
      {
        const auto & fr = model.frames[i];
        if (fr.name != name || (int)fr.parentJoint != joint || fr.placement.rotation() != R
            || fr.placement.translation() != p)
          throw std::runtime_error("compiled core: frame '" + name + "' differs from the parsed URDF");
      }
      else
        // massless points, not appended to the joint's inertia (as pinmodel/model.py adds them)
        model.addFrame(pin::Frame(name, (pin::JointIndex)joint, (pin::FrameIndex)parent, SE3(R, p), pin::OP_FRAME),
                       false);
    }
    nq = model.nq;
    nv = model.nv;
    nj = model.njoints - 1;
    const auto arm = get<std::vector<double>>(d, "armature");
    const auto grav = get<std::vector<double>>(d, "gravity");
    for (int i = 0; i < nv; ++i)
      model.armature[i] = arm[(size_t)i];
    model.gravity.linear(V3(grav[0], grav[1], grav[2]));
    model0 = model;
    model0.gravity.linear(V3::Zero());
    q_lower = CMapVec(get<std::vector<double>>(d, "q_lower").data(), nq);
    q_upper = CMapVec(get<std::vector<double>>(d, "q_upper").data(), nq);
    q_home = CMapVec(get<std::vector<double>>(d, "q_home").data(), nq);

    int row = 0;
    for (const auto & c : get<py::list>(d, "closures"))
    {
      auto t = c.cast<py::tuple>();
      Closure cl{t[0].cast<bool>(), t[1].cast<int>(), t[2].cast<int>(), t[3].cast<std::vector<int>>(), row};
      row += (int)cl.axes.size();
      closures.push_back(cl);
    }
    nc = row;
    act_v = get<std::vector<int>>(d, "act_v");
    coord_v = get<std::vector<int>>(d, "coord_v");
    ref_axes = get<std::vector<int>>(d, "ref_axes");
    ref_frame = get<int>(d, "ref_frame");
    na = (int)act_v.size();
    nt = coord_v.empty() ? (int)ref_axes.size() : (int)coord_v.size();
    if (nc + nt != nv || na != nt)
      throw std::runtime_error("compiled core: closure rows + task coordinates != nv");
    for (const auto & c : get<py::list>(d, "cones"))
    {
      auto t = c.cast<py::tuple>();
      auto a1 = t[2].cast<std::vector<double>>(), a2 = t[3].cast<std::vector<double>>();
      Cone cn{t[0].cast<int>(), t[1].cast<int>(), V3(a1[0], a1[1], a1[2]), V3(a2[0], a2[1], a2[2]),
              t[4].cast<double>()};
      const auto & fr1 = model.frames[(size_t)cn.f1];
      const auto & fr2 = model.frames[(size_t)cn.f2];
      cn.j1 = (int)fr1.parentJoint;
      cn.j2 = (int)fr2.parentJoint;
      cn.b1 = fr1.placement.rotation() * cn.a1;
      cn.b2 = fr2.placement.rotation() * cn.a2;
      cones.push_back(cn);
    }
    for (const auto & c : get<py::list>(d, "joint_limits"))
    {
      auto t = c.cast<py::tuple>();
      jlims.push_back({t[0].cast<int>(), t[1].cast<double>(), t[2].cast<double>()});
    }
    for (const auto & c : get<py::list>(d, "friction"))
    {
      auto e = c.cast<py::dict>();
      Friction f;
      f.type = get<int>(e, "type");
      f.iv = get<std::vector<int>>(e, "iv");
      f.radii = get<std::vector<double>>(e, "radii");
      f.mu_c = get<double>(e, "mu_c");
      f.mu_v = get<double>(e, "mu_v");
      f.reaction = get<int>(e, "reaction");
      f.closure = get<int>(e, "closure");
      f.b1 = get<int>(e, "b1");
      f.b2 = get<int>(e, "b2");
      f.relative = get<bool>(e, "relative");
      fric.push_back(f);
    }
    app_frames = get<std::vector<int>>(d, "app_frames");
    const auto inc = get<std::vector<std::vector<double>>>(d, "incidence");
    incidence.resize(nj, (Eigen::Index)app_frames.size());
    for (int j = 0; j < nj; ++j)
      for (size_t a = 0; a < app_frames.size(); ++a)
        incidence(j, (Eigen::Index)a) = inc[(size_t)j][a];
    pos_tol = get<double>(d, "position_tol");
    sing_cond = get<double>(d, "singular_cond");
    numeric_cond = get<double>(d, "numeric_cond");
    max_newton = get<int>(d, "max_newton");
    static const char * const constant_s[] = {
      "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned", "JointModelRUBX",
      "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned", "JointModelPX", "JointModelPY",
      "JointModelPZ", "JointModelPrismaticUnaligned"};
    for (int j = 1; j < model.njoints; ++j)
    {
      const std::string sn = model.joints[(size_t)j].shortname();
      world_ok = world_ok && std::find(std::begin(constant_s), std::end(constant_s), sn) != std::end(constant_s);
    }
    jv.assign((size_t)model.njoints, 0);
    jn.assign((size_t)model.njoints, 0);
    for (int j = 1; j < model.njoints; ++j)
    {
      jv[(size_t)j] = model.joints[(size_t)j].idx_v();
      jn[(size_t)j] = model.joints[(size_t)j].nv();
    }
    support_cols.resize((size_t)model.njoints);
    for (int j = 1; j < model.njoints; ++j)
      for (const auto s : model.supports[(size_t)j])
        if (s > 0)
          for (int c = 0; c < model.joints[s].nv(); ++c)
            support_cols[(size_t)j].push_back(model.joints[s].idx_v() + c);
    // M's pattern: M_ij != 0 only when joint i supports joint j or j supports i (the
    // legs of a parallel mechanism are separate branches: M is block diagonal)
    {
      std::vector<int> dof_joint((size_t)nv, 0);
      for (int j = 1; j < model.njoints; ++j)
        for (int a = 0; a < jn[(size_t)j]; ++a)
          dof_joint[(size_t)(jv[(size_t)j] + a)] = j;
      const auto supports = [&](int i, int j) { // dof i in the support of dof j's joint
        const auto & sc = support_cols[(size_t)dof_joint[(size_t)j]];
        return std::find(sc.begin(), sc.end(), i) != sc.end();
      };
      m_rows.assign((size_t)nv, {});
      for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nv; ++i)
          if (supports(i, j) || supports(j, i))
            m_rows[(size_t)j].push_back(i);
    }
    // K's pattern: a closure or task row has entries in the columns supporting its frames
    std::vector<std::vector<char>> S((size_t)nv, std::vector<char>((size_t)nv, 0));
    const auto mark = [&](int r, int fid) {
      for (int c : support_cols[(size_t)model.frames[(size_t)fid].parentJoint])
        S[(size_t)r][(size_t)c] = 1;
    };
    for (const auto & c : closures)
      for (size_t i = 0; i < c.axes.size(); ++i)
      {
        mark(c.row0 + (int)i, c.f1);
        mark(c.row0 + (int)i, c.f2);
      }
    for (int i = 0; i < nt; ++i)
      if (!coord_v.empty())
        S[(size_t)(nc + i)][(size_t)coord_v[(size_t)i]] = 1;
      else
        mark(nc + i, ref_frame);
    kform = BlockForm(S);
    // the kinematics pass for revolute and prismatic joints of constant axis; their axes
    // from Pinocchio's own joint Jacobian at the neutral configuration (S = oMi^-1 J_i)
    static const char * const kin_s[] = {"JointModelRX", "JointModelRY", "JointModelRZ",
                                         "JointModelRevoluteUnaligned", "JointModelPX", "JointModelPY",
                                         "JointModelPZ"};
    bool kin_ok = true;
    for (int j = 1; j < model.njoints; ++j)
    {
      const std::string sn = model.joints[(size_t)j].shortname();
      kin_ok = kin_ok && std::find(std::begin(kin_s), std::end(kin_s), sn) != std::end(kin_s);
    }
    if (kin_ok)
    {
      Data d0(model);
      pin::computeJointJacobians(model, d0, pin::neutral(model));
      kin.resize((size_t)model.njoints);
      for (int j = 1; j < model.njoints; ++j)
      {
        KinJoint & kj = kin[(size_t)j];
        const std::string sn = model.joints[(size_t)j].shortname();
        kj.type = sn.find("JointModelR") == 0 ? 1 : 2;
        kj.iq = model.joints[(size_t)j].idx_q();
        kj.iv = model.joints[(size_t)j].idx_v();
        kj.parent = (int)model.parents[(size_t)j];
        kj.R = model.jointPlacements[(size_t)j].rotation();
        kj.p = model.jointPlacements[(size_t)j].translation();
        kj.rot_id = kj.R == M3::Identity();
        kj.pos_zero = kj.p == V3::Zero();
        const pin::Motion S = d0.oMi[(size_t)j].actInv(pin::Motion(V6(d0.J.col(kj.iv))));
        kj.a = kj.type == 1 ? V3(S.angular()) : V3(S.linear());
        const char last = sn.back();
        kj.axis = last == 'X' ? 0 : last == 'Y' ? 1 : last == 'Z' ? 2 : -1;
        if (kj.axis >= 0)
          kj.a = V3::Unit(kj.axis);
      }
    }
  }

} // namespace pkm
