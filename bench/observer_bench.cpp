// Network passes of an observer model: the whole image, a tracking window,
// the views without a prior in one batch, at 1 and 2 threads; the figures
// behind `eval --profile`'s network stage.
//
//   build/bench/observer_bench MODEL.hsm [PASSES (100)]

#include "nn/observer_network.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace hyperservo;

namespace {

template <class Pass>
double millisecondsPerPass(int passes, Pass pass) {
  pass();  // the first pass allocates
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < passes; ++i) pass();
  return 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / passes;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: observer_bench MODEL.hsm [PASSES >= 1]\n");
    return 2;
  }
  const int passes = argc > 2 ? std::atoi(argv[2]) : 100;
  if (passes < 1) return 2;
  const ModelFile file = ModelFile::load(argv[1]);
  const ObserverSpec spec = observerSpecFromMetadata(file.metadata, argv[1]);
  ObserverNet net(spec), frozen(spec);
  net->importFrom(file);
  net->eval();
  frozen->importFrom(file);
  frozen->freezeForInference();  // NeuralObserver's copy
  torch::NoGradGuard noGrad;
  const torch::Tensor one = torch::rand({1, 3, spec.inputHeight, spec.inputWidth});
  const torch::Tensor eight = torch::rand({8, 3, spec.inputHeight, spec.inputWidth});
  const int64_t cellsX = spec.inputWidth / spec.stride, cellsY = spec.inputHeight / spec.stride;
  // A tag of about 100 camera pixels tracked with a 40 px radius: ~ 200 camera px square.
  const int64_t side = 200 / 2 / spec.stride;
  const HeatmapWindow window{cellsX / 2 - side / 2, cellsY / 2 - side / 2, cellsX / 2 + side / 2,
                             cellsY / 2 + side / 2};
  std::printf("largest difference, frozen copy - as trained: %.3g\n",
              (frozen->forward(one) - net->forward(one)).abs().max().item<double>());
  std::printf(
      "| network | threads | whole image (ms) | window %lldx%lld cells (ms) | 8 views, one batch (ms) |\n"
      "| --- | --- | --- | --- | --- |\n",
      static_cast<long long>(side), static_cast<long long>(side));
  for (int threads : {1, 2}) {
    torch::set_num_threads(threads);
    for (ObserverNet* n : {&net, &frozen}) {
      const double whole = millisecondsPerPass(passes, [&] { (*n)->forward(one); });
      const double windowed = millisecondsPerPass(passes, [&] { (*n)->forwardWindow(one, window); });
      const double batch = millisecondsPerPass(std::max(1, passes / 8), [&] { (*n)->forward(eight); });
      std::printf("| %s | %d | %.2f | %.2f | %.2f |\n", n == &net ? "as trained" : "frozen (BN folded, channels last)",
                  threads, whole, windowed, batch);
    }
  }
  return 0;
}
