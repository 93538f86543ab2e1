// Times pinocchio::computeABADerivatives (header-only, compiled with the
// extension's C_FLAGS; LOCAL convention; the external force on the root) for
// the tree of tests/support/pinocchio_model.py:dump_text: ddq and its
// derivatives with respect to q, v and tau (data.ddq_dq, data.ddq_dv,
// data.Minv), the Jacobian kanechain's kc_jacobian is timed against
// (benchmarks/bench_jacobian.py).  Prints ddq and Minv (both triangles) for
// the driver's agreement check.
//
// usage: pinocchio_aba_derivatives_bench MODEL.txt SAMPLES MIN_SAMPLE_NS
#include <cstdio>
#include <stdexcept>

#include "pinocchio_problem.h"
#include <pinocchio/algorithm/aba-derivatives.hpp>

struct Context
{
  const Problem * p;
  pin::Data * data;
};

static void eval(void * ctx_)
{
  Context * ctx = static_cast<Context *>(ctx_);
  const Problem & p = *ctx->p;
  pin::computeABADerivatives(p.model, *ctx->data, p.q, p.v, p.tau, p.fext);
}

int main(int argc, char ** argv)
{
  if (argc != 4)
  {
    std::fprintf(stderr, "usage: %s MODEL.txt SAMPLES MIN_SAMPLE_NS\n", argv[0]);
    return 2;
  }
  try
  {
    const Problem p = read_problem(argv[1]);
    pin::Data data(p.model);
    Context ctx{&p, &data};
    time_and_print_ddq(eval, &ctx, argv[2], argv[3], data);
    // computeABADerivatives fills Minv's upper triangle
    data.Minv.triangularView<Eigen::StrictlyLower>() = data.Minv.transpose().triangularView<Eigen::StrictlyLower>();
    std::printf("Minv");
    for (Eigen::Index i = 0; i < data.Minv.rows(); ++i)
      for (Eigen::Index j = 0; j < data.Minv.cols(); ++j)
        std::printf(" %.17g", data.Minv(i, j));
    std::printf("\n");
  }
  catch (const std::exception & e)
  {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
