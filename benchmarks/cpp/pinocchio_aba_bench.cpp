// Times pinocchio::aba (LOCAL convention, with the external force on the
// root) for the tree written by tests/support/pinocchio_model.py:dump_text, and
// prints its ddq so the Python driver can check it against the kanechain
// kernel and the NumPy reference.
//
// Built twice by benchmarks/bench_kernels.py:
//  - header-only (the default): aba compiled here with -O3 -march=native,
//    like the kanechain C kernel it is compared with;
//  - with -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION, calling aba through
//    Eigen::Ref arguments, so the instantiation compiled into the wheel's
//    libpinocchio_default is what runs (Pinocchio as shipped).
//
// usage: pinocchio_aba_bench MODEL.txt SAMPLES MIN_SAMPLE_NS [local|world] [fext|tau]
//   local|world: the convention of aba's internal frames (default local);
//   fext|tau: the force and torque at B as aba's external force on the root
//   joint (default), or as the free flyer's joint torque tau[0:6] (the same
//   generalized force, LOCAL frame: linear, angular), calling the aba without
//   external forces.  ddq is the same in all four.
#include <cstdio>
#include <stdexcept>
#include <string>

#include "pinocchio_problem.h"
#include <pinocchio/algorithm/aba.hpp>

struct Context
{
  const Problem * p;
  pin::Data * data;
  pin::Convention convention;
  bool with_fext;
};

static void eval(void * ctx_)
{
  Context * ctx = static_cast<Context *>(ctx_);
  const Problem & p = *ctx->p;
#ifdef PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  using Ref = Eigen::Ref<const Eigen::VectorXd>;
  const Ref q(p.q), v(p.v), tau(p.tau);
  if (ctx->with_fext)
    pin::aba<double, 0, pin::JointCollectionDefaultTpl, Ref, Ref, Ref, pin::Force,
             std::allocator<pin::Force>>(p.model, *ctx->data, q, v, tau, p.fext,
                                         ctx->convention);
  else
    pin::aba<double, 0, pin::JointCollectionDefaultTpl, Ref, Ref, Ref>(p.model, *ctx->data, q, v, tau,
                                                                       ctx->convention);
#else
  if (ctx->with_fext)
    pin::aba(p.model, *ctx->data, p.q, p.v, p.tau, p.fext, ctx->convention);
  else
    pin::aba(p.model, *ctx->data, p.q, p.v, p.tau, ctx->convention);
#endif
}

int main(int argc, char ** argv)
{
  if (argc < 4 || argc > 6)
  {
    std::fprintf(stderr, "usage: %s MODEL.txt SAMPLES MIN_SAMPLE_NS [local|world] [fext|tau]\n", argv[0]);
    return 2;
  }
  const std::string convention = argc >= 5 ? argv[4] : "local";
  const std::string forces = argc >= 6 ? argv[5] : "fext";
  if (convention != "local" && convention != "world")
  {
    std::fprintf(stderr, "convention must be local or world, not %s\n", convention.c_str());
    return 2;
  }
  if (forces != "fext" && forces != "tau")
  {
    std::fprintf(stderr, "forces must be fext or tau, not %s\n", forces.c_str());
    return 2;
  }
  try
  {
    Problem p = read_problem(argv[1]);
    if (forces == "tau")
    {
      // the root's external force, in its LOCAL frame, is the free flyer's generalized force
      p.tau.head<3>() = p.fext[1].linear();
      p.tau.segment<3>(3) = p.fext[1].angular();
    }
    pin::Data data(p.model);
    Context ctx{&p, &data,
                convention == "world" ? pin::Convention::WORLD : pin::Convention::LOCAL,
                forces == "fext"};
    time_and_print_ddq(eval, &ctx, argv[2], argv[3], data);
  }
  catch (const std::exception & e)
  {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
