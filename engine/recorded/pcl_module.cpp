// The PCL module (libtg_pcl_io.so): PCD reading, PCD / PLY writing and plane segmentation
// behind a C interface, loaded by recorded/recorded.cpp on first use, so that PCL (and the VTK
// its IO links) costs nothing to runs that never touch a cloud file.
#include <pcl/ModelCoefficients.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/PointIndices.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

void say(char* err, int errlen, const std::string& what) { std::snprintf(err, static_cast<std::size_t>(errlen), "%s", what.c_str()); }

const pcl::PCLPointField* find_field(const pcl::PCLPointCloud2& c, const char* name) {
  for (const auto& f : c.fields)
    if (f.name == name) return &f;
  return nullptr;
}

std::size_t type_bytes(std::uint8_t t) {
  switch (t) {
    case pcl::PCLPointField::INT8: case pcl::PCLPointField::UINT8: return 1;
    case pcl::PCLPointField::INT16: case pcl::PCLPointField::UINT16: return 2;
    case pcl::PCLPointField::INT32: case pcl::PCLPointField::UINT32: case pcl::PCLPointField::FLOAT32: return 4;
    case pcl::PCLPointField::FLOAT64: return 8;
    default: return 0;
  }
}

// One value of a field as a double, whatever its stored type.
double read_value(const std::uint8_t* p, std::uint8_t t) {
  auto get = [&](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  switch (t) {
    case pcl::PCLPointField::INT8: return get(std::int8_t{});
    case pcl::PCLPointField::UINT8: return get(std::uint8_t{});
    case pcl::PCLPointField::INT16: return get(std::int16_t{});
    case pcl::PCLPointField::UINT16: return get(std::uint16_t{});
    case pcl::PCLPointField::INT32: return get(std::int32_t{});
    case pcl::PCLPointField::UINT32: return get(std::uint32_t{});
    case pcl::PCLPointField::FLOAT32: return get(float{});
    default: return get(double{});
  }
}

}  // namespace

extern "C" {

// 0 and *xyz (free with tg_pcl_free) holding *n points as x, y, z floats, and the header's
// VIEWPOINT as PCL reads it (tx ty tz qw qx qy qz; 0 0 0 1 0 0 0 when absent) in viewpoint[7];
// non-zero and a message in err on failure.
__attribute__((visibility("default"))) int tg_pcl_read_pcd(const char* path, float** xyz, long* n, long* dropped,
                                                          double* viewpoint, char* err, int errlen) {
  try {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    pcl::PCLPointCloud2 blob;
    pcl::PCDReader reader;
    Eigen::Vector4f origin = Eigen::Vector4f::Zero();
    Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
    int version = 0;
    if (reader.read(path, blob, origin, orientation, version) < 0) {
      say(err, errlen, "PCL cannot read it as a PCD file (corrupt header or data?)");
      return 1;
    }
    const pcl::PCLPointField* fx = find_field(blob, "x");
    const pcl::PCLPointField* fy = find_field(blob, "y");
    const pcl::PCLPointField* fz = find_field(blob, "z");
    if (!fx || !fy || !fz) {
      say(err, errlen, "the cloud has no x, y, z fields");
      return 1;
    }
    // x, y, z are read here, field by field at their offsets and in their stored types (F 4 or
    // 8, I or U), after checking the blob's layout: PCL's own conversion trusts it and reads
    // past the data of a cloud whose header disagrees with its data.
    const std::size_t points = static_cast<std::size_t>(blob.width) * blob.height;
    const std::size_t step = blob.point_step;
    for (const pcl::PCLPointField* f : {fx, fy, fz}) {
      const std::size_t b = type_bytes(f->datatype);
      if (b == 0 || f->count < 1 || f->offset + b > step) {
        say(err, errlen, "field " + f->name + " does not fit in a point's bytes (corrupt header?)");
        return 1;
      }
    }
    if (points > 0 && (static_cast<std::size_t>(blob.row_step) < step * blob.width ||
                       blob.data.size() / blob.height < blob.row_step)) {
      say(err, errlen, "the data is shorter than the header's points (corrupt or truncated file?)");
      return 1;
    }
    *xyz = static_cast<float*>(std::malloc(sizeof(float) * 3 * (points + 1)));
    if (!*xyz) {
      say(err, errlen, "out of memory");
      return 1;
    }
    long k = 0, bad = 0;
    for (std::size_t r = 0; r < blob.height; ++r)
      for (std::size_t c = 0; c < blob.width; ++c) {
        const std::uint8_t* p = blob.data.data() + r * blob.row_step + c * step;
        const double x = read_value(p + fx->offset, fx->datatype);
        const double y = read_value(p + fy->offset, fy->datatype);
        const double z = read_value(p + fz->offset, fz->datatype);
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || std::fabs(x) > 3e38 || std::fabs(y) > 3e38 ||
            std::fabs(z) > 3e38) {
          ++bad;
          continue;
        }
        (*xyz)[3 * k] = static_cast<float>(x);
        (*xyz)[3 * k + 1] = static_cast<float>(y);
        (*xyz)[3 * k + 2] = static_cast<float>(z);
        ++k;
      }
    *n = k;
    *dropped = bad;
    const double vp[7] = {origin[0], origin[1], origin[2], orientation.w(), orientation.x(), orientation.y(), orientation.z()};
    std::memcpy(viewpoint, vp, sizeof vp);
    return 0;
  } catch (const std::exception& e) {
    say(err, errlen, std::string("PCL: ") + e.what());
    return 1;
  }
}

__attribute__((visibility("default"))) void tg_pcl_free(float* xyz) { std::free(xyz); }

// Labelled, coloured points to .pcd (binary) or .ply (binary); 0 on success.
__attribute__((visibility("default"))) int tg_pcl_write(const char* path, const float* xyz, const int* labels,
                                                       const unsigned char* rgb, long n, int ply, char* err,
                                                       int errlen) {
  try {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    pcl::PointCloud<pcl::PointXYZRGBL> cloud;
    cloud.resize(static_cast<std::size_t>(n));
    for (long i = 0; i < n; ++i) {
      auto& p = cloud[static_cast<std::size_t>(i)];
      p.x = xyz[3 * i];
      p.y = xyz[3 * i + 1];
      p.z = xyz[3 * i + 2];
      p.r = rgb[3 * i];
      p.g = rgb[3 * i + 1];
      p.b = rgb[3 * i + 2];
      p.label = static_cast<std::uint32_t>(labels[i]);
    }
    cloud.width = static_cast<std::uint32_t>(n);
    cloud.height = 1;
    cloud.is_dense = true;
    const int r = ply ? pcl::io::savePLYFileBinary(path, cloud) : pcl::io::savePCDFileBinary(path, cloud);
    if (r < 0) {
      say(err, errlen, "PCL could not write it");
      return 1;
    }
    return 0;
  } catch (const std::exception& e) {
    say(err, errlen, std::string("PCL: ") + e.what());
    return 1;
  }
}

// The plane with the most of the n points (x, y, z floats) within `tolerance`: PCL's
// SACSegmentation with SACMODEL_PLANE and RANSAC (its fixed seed: the same plane on every run),
// the coefficients refined on the inliers and the inliers chosen again by them. 0, *count
// inlier indices (ascending) in inliers (room for n) and a b c d in coefficients; no plane
// (*count 0) when RANSAC finds none. Non-zero and a message in err on failure.
__attribute__((visibility("default"))) int tg_pcl_fit_plane(const float* xyz, long n, double tolerance, int max_iterations,
                                                           long* inliers, long* count, double* coefficients, char* err,
                                                           int errlen) {
  try {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    *count = 0;
    if (n < 3) return 0;
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->resize(static_cast<std::size_t>(n));
    for (long i = 0; i < n; ++i) {
      auto& p = (*cloud)[static_cast<std::size_t>(i)];
      p.x = xyz[3 * i];
      p.y = xyz[3 * i + 1];
      p.z = xyz[3 * i + 2];
    }
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(tolerance);
    seg.setMaxIterations(max_iterations);
    seg.setInputCloud(cloud);
    pcl::PointIndices found;
    pcl::ModelCoefficients model;
    seg.segment(found, model);
    if (found.indices.empty() || model.values.size() != 4) return 0;
    for (int k = 0; k < 4; ++k) coefficients[k] = model.values[static_cast<std::size_t>(k)];
    std::sort(found.indices.begin(), found.indices.end());
    for (std::size_t i = 0; i < found.indices.size(); ++i) inliers[i] = found.indices[i];
    *count = static_cast<long>(found.indices.size());
    return 0;
  } catch (const std::exception& e) {
    say(err, errlen, std::string("PCL: ") + e.what());
    return 1;
  }
}

}  // extern "C"
