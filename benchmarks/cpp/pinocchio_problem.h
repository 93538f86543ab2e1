// The benchmark's Pinocchio problem: the tree written by
// tests/support/pinocchio_model.py:dump_text (joints, bodies, q, v, tau and the
// external force on the root), read into a pinocchio::Model and its state; and
// the timing and ddq printed as the Python drivers read them.  Shared by the aba
// and the aba-derivatives timing programs.
#ifndef KC_PINOCCHIO_PROBLEM_H
#define KC_PINOCCHIO_PROBLEM_H

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp> // Pinocchio 4: model, data and joints

#include "timing.h"

namespace pin = pinocchio;

struct Problem
{
  pin::Model model;
  Eigen::VectorXd q, v, tau;
  std::vector<pin::Force> fext;
};

static Eigen::VectorXd read_vector(std::istringstream & in)
{
  std::vector<double> xs;
  double x;
  while (in >> x)
    xs.push_back(x);
  return Eigen::Map<Eigen::VectorXd>(xs.data(), (Eigen::Index)xs.size());
}

static Problem read_problem(const char * path)
{
  std::ifstream file(path);
  if (!file)
    throw std::runtime_error(std::string(path) + ": cannot open");
  Problem p;
  p.model.gravity.setZero();
  std::string line;
  while (std::getline(file, line))
  {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "njoints")
      continue;
    if (key == "joint")
    {
      int parent;
      std::string code;
      in >> parent >> code;
      Eigen::Vector3d axis;
      if (code == "u")
        in >> axis[0] >> axis[1] >> axis[2];
      double R[9], t[3], m, c[3], I[9];
      for (double & x : R) in >> x;
      for (double & x : t) in >> x;
      in >> m;
      for (double & x : c) in >> x;
      for (double & x : I) in >> x;
      if (!in)
        throw std::runtime_error(std::string(path) + ": short joint line");
      const Eigen::Matrix3d rotation = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R);
      const Eigen::Vector3d translation = Eigen::Map<Eigen::Vector3d>(t);
      const pin::SE3 placement(rotation, translation);
      const std::string name = "joint" + std::to_string(p.model.njoints);
      pin::JointIndex id;
      if (code == "f")
        id = p.model.addJoint((pin::JointIndex)parent, pin::JointModelFreeFlyer(), placement, name);
      else if (code == "x")
        id = p.model.addJoint((pin::JointIndex)parent, pin::JointModelRX(), placement, name);
      else if (code == "y")
        id = p.model.addJoint((pin::JointIndex)parent, pin::JointModelRY(), placement, name);
      else if (code == "z")
        id = p.model.addJoint((pin::JointIndex)parent, pin::JointModelRZ(), placement, name);
      else if (code == "u")
        id = p.model.addJoint((pin::JointIndex)parent, pin::JointModelRevoluteUnaligned(axis),
                              placement, name);
      else
        throw std::runtime_error(std::string(path) + ": unknown joint code " + code);
      const Eigen::Matrix3d Ic = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(I);
      const Eigen::Vector3d lever = Eigen::Map<Eigen::Vector3d>(c);
      p.model.appendBodyToJoint(id, pin::Inertia(m, lever, pin::Symmetric3(Ic)), pin::SE3::Identity());
    }
    else if (key == "q")
      p.q = read_vector(in);
    else if (key == "v")
      p.v = read_vector(in);
    else if (key == "tau")
      p.tau = read_vector(in);
    else if (key == "fext")
    {
      Eigen::VectorXd f = read_vector(in);
      p.fext.assign((size_t)p.model.njoints, pin::Force::Zero());
      p.fext[1] = pin::Force(f.head<3>(), f.tail<3>());
    }
  }
  if (p.q.size() != p.model.nq || p.v.size() != p.model.nv || p.tau.size() != p.model.nv
      || (int)p.fext.size() != p.model.njoints)
    throw std::runtime_error(std::string(path) + ": state sizes do not match the model");
  return p;
}

// Times eval(ctx) with SAMPLES and MIN_SAMPLE_NS as given on the command line,
// evaluates it once more so that data holds its results, and prints the timing
// and data.ddq (every digit), a line each: what benchmarks/bench_kernels.py's
// run_timer reads.  A program prints what else it checks after these lines.
static void time_and_print_ddq(kc_eval_fn eval, void * ctx, const char * samples,
                               const char * min_sample_ns, const pin::Data & data)
{
  const kc_timing t = kc_time(eval, ctx, std::atoi(samples), std::atof(min_sample_ns));
  eval(ctx);
  std::printf("median_ns %.6g\nmin_ns %.6g\nq1_ns %.6g\nq3_ns %.6g\ninner %ld\nsamples %d\n",
              t.median_ns, t.min_ns, t.q1_ns, t.q3_ns, t.inner, t.samples);
  std::printf("ddq");
  for (Eigen::Index i = 0; i < data.ddq.size(); ++i)
    std::printf(" %.17g", data.ddq[i]);
  std::printf("\n");
}

#endif // KC_PINOCCHIO_PROBLEM_H
