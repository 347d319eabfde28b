// Stock PCL ESF, exactly as libpcl_features 1.13 ships it: the reference for tests and benchmarks.
// This file must not see pcl/features/impl/esf.hpp, so that the compiler links the library's own
// instantiation instead of compiling one here.
#include <pcl/features/esf.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "seeded_esf.hpp"

namespace toolsub {

EsfHistogram stock_esf(const float* xyz, std::size_t count) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    (*cloud)[i].x = xyz[3 * i];
    (*cloud)[i].y = xyz[3 * i + 1];
    (*cloud)[i].z = xyz[3 * i + 2];
  }
  pcl::ESFEstimation<pcl::PointXYZ, pcl::ESFSignature640> estimator;
  estimator.setInputCloud(cloud);
  pcl::PointCloud<pcl::ESFSignature640> output;
  estimator.compute(output);
  if (output.size() != 1) throw std::runtime_error("PCL's ESFEstimation produced no descriptor");
  EsfHistogram hist;
  std::copy(output[0].histogram, output[0].histogram + kEsfLength, hist.begin());
  return hist;
}

}  // namespace toolsub
