#include <cstdio>

#include <signloc/fixed_vector.hpp>
#include <signloc/limits.hpp>
#include <signloc/status.hpp>

int main() {
  signloc::FixedVector<int, 2> v;
  const bool all_fit = v.push_back(1) && v.push_back(2) && !v.push_back(3);
  std::printf("consumer: %s max image %dx%d overflow %llu\n",
              signloc::toString(signloc::StatusCode::kOk), signloc::limits::kMaxImageWidth,
              signloc::limits::kMaxImageHeight, static_cast<unsigned long long>(v.overflowCount()));
  return all_fit && v.overflowCount() == 1 ? 0 : 1;
}
