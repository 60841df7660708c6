// pkm-xval compiled reference core: the Python entry (evaluate, its output arena) and the module
// (see core.hpp for the layout of the core).

#include "core.hpp"

namespace pkm
{

  // ------------------------------------------------------------------ Python entry
  // The outputs of one evaluate call, laid out in one numpy allocation: each output is a
  // view of it (base = the arena). One large block is faulted in by 2 MB pages (numpy
  // advises huge pages from 4 MB), where ~35 separate arrays of 0.1-8 MB each are mostly
  // faulted in by 4 KB pages: on the project's machine the kernel's page faults of a
  // separate-array batch cost 0.7-1.4 us per state, a fifth of the core's own time.
  struct Arena
  {
    struct Item
    {
      std::string key;
      std::vector<py::ssize_t> shape;
      bool i32;
      void ** dst;
      size_t offset;
    };
    std::vector<Item> items;
    size_t bytes = 0;

    template<class T>
    void add(const char * key, std::vector<py::ssize_t> shape, T *& dst)
    {
      static_assert(std::is_same<T, double>::value || std::is_same<T, int32_t>::value, "double or int32");
      size_t n = sizeof(T);
      for (auto s : shape)
        n *= (size_t)s;
      items.push_back({key, std::move(shape), std::is_same<T, int32_t>::value, (void **)&dst, bytes});
      bytes += (n + 63) / 64 * 64; // each output on a cache line of its own
    }

    void make(py::dict & res, py::ssize_t N, Out & out)
    {
      py::array_t<double> arena((py::ssize_t)std::max<size_t>(bytes / sizeof(double), 1));
      char * base = (char *)arena.mutable_data();
      for (auto & it : items)
      {
        void * p = base + it.offset;
        *it.dst = p;
        size_t row = it.i32 ? sizeof(int32_t) : sizeof(double);
        for (size_t d = 1; d < it.shape.size(); ++d)
          row *= (size_t)it.shape[d];
        if (N > 0 && row > 0)
          out.rows.emplace_back((char *)p, row);
        if (it.i32)
          res[it.key.c_str()] = py::array_t<int32_t>(it.shape, (int32_t *)p, arena);
        else
          res[it.key.c_str()] = py::array_t<double>(it.shape, (double *)p, arena);
      }
    }
  };

  py::dict Core::evaluate(py::array_t<double, py::array::c_style | py::array::forcecast> X,
                          py::array_t<double, py::array::c_style | py::array::forcecast> XD,
                          py::array_t<double, py::array::c_style | py::array::forcecast> XDD,
                          const py::dict & opts)
  {
    if (X.ndim() != 2 || X.shape(1) != nt)
      throw std::invalid_argument("x: expected shape (N, " + std::to_string(nt) + ")");
    const py::ssize_t N = X.shape(0);
    for (auto * a : {&XD, &XDD})
      if (a->ndim() != 2 || a->shape(0) != N || a->shape(1) != nt)
        throw std::invalid_argument("xdot, xddot: expected the shape of x");
    Options o;
    o.friction = opts.contains("friction") && opts["friction"].cast<bool>();
    o.gravity = !opts.contains("gravity") || opts["gravity"].cast<bool>();
    o.check = !opts.contains("check") || opts["check"].cast<bool>();
    o.kinematics = !opts.contains("kinematics") || opts["kinematics"].cast<bool>();
    o.reduced = !opts.contains("reduced") || opts["reduced"].cast<bool>();
    o.decompose = opts.contains("decompose") && opts["decompose"].cast<bool>();
    o.stop_on_error = !opts.contains("stop_on_error") || opts["stop_on_error"].cast<bool>();
    if (opts.contains("wrench") && !opts["wrench"].is_none())
    {
      const auto wv = opts["wrench"].cast<std::vector<double>>();
      if (wv.size() != 6)
        throw std::invalid_argument("wrench: expected 6 numbers");
      o.has_wrench = true;
      for (int i = 0; i < 6; ++i)
        o.wrench[i] = wv[(size_t)i];
    }
    // per-state arrays stay alive in these holders for the whole call
    py::array_t<double, py::array::c_style | py::array::forcecast> wrenches_arr, tau_arr;
    if (opts.contains("wrenches") && !opts["wrenches"].is_none())
    {
      wrenches_arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(opts["wrenches"]);
      if (!wrenches_arr || wrenches_arr.ndim() != 2 || wrenches_arr.shape(0) != N || wrenches_arr.shape(1) != 6)
        throw std::invalid_argument("wrenches: expected shape (N, 6)");
      o.wrenches = wrenches_arr.data();
    }
    if (opts.contains("tau_extra") && !opts["tau_extra"].is_none())
    {
      tau_arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(opts["tau_extra"]);
      if (!tau_arr || tau_arr.ndim() != 2 || tau_arr.shape(0) != N || tau_arr.shape(1) != nv)
        throw std::invalid_argument("tau_extra: expected shape (N, nv)");
      o.tau_extra = tau_arr.data();
    }
    if (opts.contains("spring_k") && !opts["spring_k"].is_none())
    {
      o.spring_k = opts["spring_k"].cast<std::vector<double>>();
      o.spring_ref = opts["spring_ref"].cast<std::vector<double>>();
      o.damping = opts["damping"].cast<std::vector<double>>();
      if ((int)o.spring_k.size() != nv || (int)o.spring_ref.size() != nv || (int)o.damping.size() != nv)
        throw std::invalid_argument("spring_k, spring_ref, damping: expected nv numbers each");
    }
    if (opts.contains("n_idle"))
    {
      o.n_idle = opts["n_idle"].cast<int>();
      if (o.n_idle < 0 || o.n_idle > nt || o.n_idle > na || na != nt)
        throw std::invalid_argument("n_idle: expected 0..nt idle coordinates (the last ones, also the last "
                                    "actuated joints; nt = na)");
    }
    if (opts.contains("warm"))
      o.warm = opts["warm"].cast<int>();
    if (opts.contains("predictor"))
      o.predictor = opts["predictor"].cast<int>();
    if (opts.contains("near"))
      o.near = opts["near"].cast<double>();
    if (opts.contains("smooth"))
      o.smooth = opts["smooth"].cast<double>();
    if (opts.contains("zero_rate"))
      o.zero_rate = opts["zero_rate"].cast<double>();
    if (opts.contains("tol"))
      o.ftol = opts["tol"].cast<double>();
    if (opts.contains("max_iter"))
      o.fmax = opts["max_iter"].cast<int>();
    if (opts.contains("order") && !opts["order"].is_none())
    {
      const auto ord = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(opts["order"]);
      if (!ord || ord.ndim() != 1)
        throw std::invalid_argument("order: expected a permutation of the N states");
      o.order.assign(ord.data(), ord.data() + ord.size());
      if ((py::ssize_t)o.order.size() != N)
        throw std::invalid_argument("order: expected a permutation of the N states");
      std::vector<char> seen((size_t)N, 0);
      for (const auto k : o.order)
      {
        if (k < 0 || k >= N || seen[(size_t)k])
          throw std::invalid_argument("order: expected a permutation of the N states");
        seen[(size_t)k] = 1;
      }
    }
    if (opts.contains("pinocchio_passes"))
      o.pinocchio_passes = opts["pinocchio_passes"].cast<bool>();
    if (opts.contains("dense_lu"))
      o.dense_lu = opts["dense_lu"].cast<bool>();
    if (opts.contains("threads"))
      o.threads = std::max(1, opts["threads"].cast<int>());
    if (o.kinematics)
    {
      if (opts.contains("angular_frames"))
        o.ang_frames = opts["angular_frames"].cast<std::vector<int>>();
      if (opts.contains("point_frames"))
        o.pt_frames = opts["point_frames"].cast<std::vector<int>>();
      if (opts.contains("rotation_frames"))
        o.rot_frames = opts["rotation_frames"].cast<std::vector<int>>();
    }
    const int nframes = (int)model.frames.size();
    for (const auto * fl : {&o.ang_frames, &o.pt_frames, &o.rot_frames})
      for (int f : *fl)
        if (f < 0 || f >= nframes)
          throw std::invalid_argument("frame id " + std::to_string(f) + " out of range");

    py::dict res;
    Out out;
    Arena arena;
    const py::ssize_t v = nv, t = nt, a_ = na, c_ = nc, j_ = nj, nf = (py::ssize_t)fric.size();
    arena.add("status", {N}, out.status);
    arena.add("detail", {N}, out.detail);
    arena.add("value", {N}, out.value);
    arena.add("newton_iterations", {N}, out.newton);
    auto d = [&](const char * key, std::vector<py::ssize_t> shape, double *& dst) {
      shape.insert(shape.begin(), N);
      arena.add(key, std::move(shape), dst);
    };
    d("q", {v}, out.q);
    d("qdot", {v}, out.qdot);
    d("qddot", {v}, out.qddot);
    d("gamma", {v}, out.gamma);
    d("G", {v, t}, out.G);
    d("J", {t, t}, out.J);
    d("cond_K", {}, out.cond_K);
    d("closure_residual", {}, out.residual);
    d("F", {a_}, out.F);
    d("lam", {c_}, out.lam);
    d("tau_f", {v}, out.tau_f);
    d("joint_force", {j_, 3}, out.jforce);
    d("joint_moment", {j_, 3}, out.jmoment);
    d("friction_change", {}, out.fric_change);
    d("element_power", {nf}, out.power);
    arena.add("friction_iterations", {N}, out.fric_it);
    if (o.reduced)
    {
      d("M_red", {t, t}, out.M_red);
      d("M_CI", {t, t}, out.M_CI);
      d("A", {t, t}, out.A_task);
      d("h", {t}, out.h);
      d("g", {t}, out.g);
      d("lam_ci", {t}, out.lam_ci);
      d("MCI", {t}, out.MCI);
    }
    if (o.n_idle > 0)
      d("xddot", {t}, out.xddot);
    if (o.kinematics)
    {
      d("angular_J", {(py::ssize_t)o.ang_frames.size(), 3, t}, out.ang_J);
      d("angular_acc", {(py::ssize_t)o.ang_frames.size(), 3}, out.ang_a);
      d("point_J", {(py::ssize_t)o.pt_frames.size(), 3, t}, out.pt_J);
      d("point_acc", {(py::ssize_t)o.pt_frames.size(), 3}, out.pt_a);
      d("rotation", {(py::ssize_t)o.rot_frames.size(), 3, 3}, out.rot);
    }
    if (o.decompose)
    {
      d("sol_M", {t, v}, out.sol_M);
      d("sol_C", {v}, out.sol_C);
      d("sol_G", {v}, out.sol_G);
      d("sol_nofriction", {v}, out.sol_nof);
    }
    arena.make(res, N, out);
    const double * Xp = X.data();
    const double * XDp = XD.data();
    const double * XDDp = XDD.data();
    {
      py::gil_scoped_release release;
      const size_t n = (size_t)N;
      const size_t nth = std::min<size_t>((size_t)o.threads, std::max<size_t>(1, n));
      if (nth <= 1)
        run(Xp, XDp, XDDp, 0, n, o, out);
      else
      {
        std::vector<std::thread> pool;
        for (size_t i = 0; i < nth; ++i)
          pool.emplace_back([&, i] { run(Xp, XDp, XDDp, n * i / nth, n * (i + 1) / nth, o, out); });
        for (auto & th : pool)
          th.join();
      }
    }
    return res;
  }

} // namespace pkm

PYBIND11_MODULE(_core, m)
{
  m.doc() = "pkm-xval compiled reference core: the closed-loop pipeline of pinmodel on Pinocchio";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  // options this build reads (pinmodel.compiled refuses to pass one to a core without it)
  m.attr("FEATURES") = py::make_tuple("wrenches", "tau_extra", "passive", "idle");
  m.attr("EIGEN_VERSION") = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "."
                            + std::to_string(EIGEN_MINOR_VERSION);
  py::class_<pkm::Core>(m, "Core")
    .def(py::init<const std::string &, const py::dict &>(), py::arg("urdf"), py::arg("description"))
    .def_readonly("nq", &pkm::Core::nq)
    .def_readonly("nv", &pkm::Core::nv)
    .def_readonly("nc", &pkm::Core::nc)
    .def_readonly("nt", &pkm::Core::nt)
    .def_readonly("na", &pkm::Core::na)
    .def_readonly("njoints", &pkm::Core::nj)
    .def_property_readonly("nframes", [](const pkm::Core & c) { return (int)c.model.frames.size(); })
    .def_readonly("world_pass", &pkm::Core::world_ok)
    .def_property_readonly("kinematics_pass", [](const pkm::Core & c) { return !c.kin.empty(); })
    .def_property_readonly("k_blocks", [](const pkm::Core & c) { return c.kform.sizes; })
    .def("evaluate", &pkm::Core::evaluate, py::arg("x"), py::arg("xdot"), py::arg("xddot"), py::arg("options"));
}
