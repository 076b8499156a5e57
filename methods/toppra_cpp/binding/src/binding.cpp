// toppbench's binding of the C++ toppra library (cmeel-toppra): one TOPP-RA problem per object.
//
// The robot arrives as plain arrays (toppbench.methods.peer_model.joint_chain) and becomes a
// pinocchio::Model here, header-only Pinocchio; the torque constraint is toppra's own
// jointTorque::Pinocchio (RNEA with the armature), the path a PiecewisePolyPath::CubicHermiteSpline
// through the path's knots, the solver toppra's Seidel, the grid the caller's gridpoints.

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <toppra/algorithm/toppra.hpp>
#include <toppra/constraint/joint_torque/pinocchio.hpp>
#include <toppra/constraint/linear_joint_acceleration.hpp>
#include <toppra/constraint/linear_joint_velocity.hpp>
#include <toppra/geometric_path/piecewise_poly_path.hpp>
#include <toppra/parametrizer/const_accel.hpp>
#include <toppra/solver/seidel.hpp>

namespace nb = nanobind;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

// One joint of the chain: kind 0 revolute, 1 prismatic; parent -1 is the world.
pinocchio::Model build_model(const std::vector<std::string>& names, const std::vector<int>& parents,
                             const std::vector<int>& kinds, const RowMatrix& axes, const RowMatrix& rotations,
                             const RowMatrix& translations, const Eigen::VectorXd& masses,
                             const RowMatrix& centers, const RowMatrix& inertias, const Eigen::VectorXd& armature,
                             const Eigen::Vector3d& gravity, const Eigen::VectorXd& torque_limit) {
  const auto n = static_cast<Eigen::Index>(names.size());
  if (parents.size() != names.size() || kinds.size() != names.size() || axes.rows() != n ||
      rotations.rows() != n || rotations.cols() != 9 || translations.rows() != n || masses.size() != n ||
      centers.rows() != n || inertias.rows() != n || inertias.cols() != 9 || armature.size() != n ||
      torque_limit.size() != n)
    throw std::invalid_argument("toppra-cpp binding: the joint arrays must all describe the same joints");
  pinocchio::Model model;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d axis = axes.row(i).transpose();
    const Eigen::Matrix3d rotation = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        rotations.row(i).data());
    const pinocchio::SE3 placement(rotation, translations.row(i).transpose());
    const auto parent = static_cast<pinocchio::JointIndex>(parents[i] + 1);
    pinocchio::JointIndex id;
    if (kinds[i] == 0)
      id = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), placement, names[i]);
    else
      id = model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), placement, names[i]);
    const Eigen::Matrix3d inertia = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        inertias.row(i).data());
    model.appendBodyToJoint(id, pinocchio::Inertia(masses[i], centers.row(i).transpose(), inertia),
                            pinocchio::SE3::Identity());
  }
  model.armature = armature;
  model.effortLimit = torque_limit;
  model.gravity.linear(gravity);
  return model;
}

class Problem {
 public:
  Problem(const std::vector<std::string>& names, const std::vector<int>& parents, const std::vector<int>& kinds,
          const RowMatrix& axes, const RowMatrix& rotations, const RowMatrix& translations,
          const Eigen::VectorXd& masses, const RowMatrix& centers, const RowMatrix& inertias,
          const Eigen::VectorXd& armature, const Eigen::Vector3d& gravity, const Eigen::VectorXd& torque_limit,
          const Eigen::VectorXd& coulomb_friction, const Eigen::VectorXd& velocity_limit,
          const Eigen::VectorXd& acceleration_limit, const Eigen::VectorXd& knots, const RowMatrix& positions,
          const RowMatrix& slopes, const Eigen::VectorXd& gridpoints, bool interpolation)
      : model_(build_model(names, parents, kinds, axes, rotations, translations, masses, centers, inertias,
                           armature, gravity, torque_limit)),
        gridpoints_(gridpoints) {
    const auto scheme = interpolation ? toppra::Interpolation : toppra::Collocation;
    auto torque = std::make_shared<toppra::constraint::jointTorque::Pinocchio<>>(model_, coulomb_friction);
    torque->discretizationType(scheme);
    toppra::LinearConstraintPtrs constraints{torque};
    if (velocity_limit.size() > 0)
      constraints.push_back(std::make_shared<toppra::constraint::LinearJointVelocity>(-velocity_limit,
                                                                                      velocity_limit));
    if (acceleration_limit.size() > 0) {
      auto acceleration = std::make_shared<toppra::constraint::LinearJointAcceleration>(-acceleration_limit,
                                                                                       acceleration_limit);
      acceleration->discretizationType(scheme);
      constraints.push_back(acceleration);
    }
    toppra::Vectors at_knots, slopes_at_knots;
    for (Eigen::Index k = 0; k < knots.size(); ++k) {
      at_knots.push_back(positions.row(k).transpose());
      slopes_at_knots.push_back(slopes.row(k).transpose());
    }
    path_ = std::make_shared<toppra::PiecewisePolyPath>(toppra::PiecewisePolyPath::CubicHermiteSpline(
        at_knots, slopes_at_knots, std::vector<double>(knots.data(), knots.data() + knots.size())));
    algorithm_ = std::make_shared<toppra::algorithm::TOPPRA>(constraints, path_);
    algorithm_->setN(static_cast<int>(gridpoints.size()) - 1);
    algorithm_->setGridpoints(gridpoints);
    algorithm_->solver(std::make_shared<toppra::solver::Seidel>());
  }

  // toppra's return code (0 = OK) and its error message.
  nb::tuple solve(double path_speed_start, double path_speed_end) {
    const auto code = algorithm_->computePathParametrization(path_speed_start, path_speed_end);
    return nb::make_tuple(static_cast<int>(code), algorithm_->getErrorMessage());
  }

  // x = ṡ² at the gridpoints (valid after an OK solve).
  Eigen::VectorXd path_speed_squared() const { return algorithm_->getParameterizationData().parametrization; }

  Eigen::VectorXd gridpoints() const { return algorithm_->getParameterizationData().gridpoints; }

  // Builds toppra's constant-acceleration parametrizer from the last solve: what its user runs.
  double make_trajectory() {
    const auto& data = algorithm_->getParameterizationData();
    trajectory_ = std::make_shared<toppra::parametrizer::ConstAccel>(path_, data.gridpoints, data.parametrization);
    if (!trajectory_->validate()) throw std::runtime_error("toppra ConstAccel: the parametrizer does not validate");
    const auto interval = trajectory_->pathInterval();
    return interval(1) - interval(0);
  }

  // q(t) (order 0), q̇ (1) or q̈ (2) at the times: shape (M, n).
  RowMatrix evaluate(const Eigen::VectorXd& times, int order) const {
    if (!trajectory_) throw std::runtime_error("toppra-cpp binding: call make_trajectory() first");
    const auto values = trajectory_->eval(times, order);
    RowMatrix out(times.size(), model_.nv);
    for (Eigen::Index k = 0; k < times.size(); ++k) out.row(k) = values[k].transpose();
    return out;
  }

  // Pinocchio's RNEA on the model built here (for the tests: the same robot as the Python side).
  Eigen::VectorXd rnea(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& a) const {
    pinocchio::Data data(model_);
    return pinocchio::rnea(model_, data, q, v, a);
  }

 private:
  pinocchio::Model model_;
  Eigen::VectorXd gridpoints_;
  std::shared_ptr<toppra::PiecewisePolyPath> path_;
  std::shared_ptr<toppra::algorithm::TOPPRA> algorithm_;
  std::shared_ptr<toppra::parametrizer::ConstAccel> trajectory_;
};

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "toppbench's binding of the C++ toppra library (TOPP-RA, Seidel solver, Pinocchio joint torques)";
  nb::class_<Problem>(m, "Problem")
      .def(nb::init<const std::vector<std::string>&, const std::vector<int>&, const std::vector<int>&,
                    const RowMatrix&, const RowMatrix&, const RowMatrix&, const Eigen::VectorXd&, const RowMatrix&,
                    const RowMatrix&, const Eigen::VectorXd&, const Eigen::Vector3d&, const Eigen::VectorXd&,
                    const Eigen::VectorXd&, const Eigen::VectorXd&, const Eigen::VectorXd&, const Eigen::VectorXd&,
                    const RowMatrix&, const RowMatrix&, const Eigen::VectorXd&, bool>(),
           nb::arg("names"), nb::arg("parents"), nb::arg("kinds"), nb::arg("axes"), nb::arg("rotations"),
           nb::arg("translations"), nb::arg("masses"), nb::arg("centers"), nb::arg("inertias"), nb::arg("armature"),
           nb::arg("gravity"), nb::arg("torque_limit"), nb::arg("coulomb_friction"), nb::arg("velocity_limit"),
           nb::arg("acceleration_limit"), nb::arg("knots"), nb::arg("positions"), nb::arg("slopes"),
           nb::arg("gridpoints"), nb::arg("interpolation"))
      .def("solve", &Problem::solve, nb::arg("path_speed_start"), nb::arg("path_speed_end"))
      .def("path_speed_squared", &Problem::path_speed_squared)
      .def("gridpoints", &Problem::gridpoints)
      .def("make_trajectory", &Problem::make_trajectory)
      .def("evaluate", &Problem::evaluate, nb::arg("times"), nb::arg("order"))
      .def("rnea", &Problem::rnea, nb::arg("q"), nb::arg("v"), nb::arg("a"));
}
