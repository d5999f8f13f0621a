// The PCL IO module (libtg_pcl_io.so): PCD reading and PCD / PLY writing behind a C interface,
// loaded by recorded/recorded.cpp on first use, so that PCL's IO (and the VTK it links) costs
// nothing to runs that never touch a cloud file.
#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

void say(char* err, int errlen, const std::string& what) { std::snprintf(err, static_cast<std::size_t>(errlen), "%s", what.c_str()); }

bool has_field(const pcl::PCLPointCloud2& c, const char* name) {
  for (const auto& f : c.fields)
    if (f.name == name) return true;
  return false;
}

}  // namespace

extern "C" {

// 0 and *xyz (free with tg_pcl_free) holding *n points as x, y, z floats; non-zero and a
// message in err on failure.
__attribute__((visibility("default"))) int tg_pcl_read_pcd(const char* path, float** xyz, long* n, long* dropped,
                                                          char* err, int errlen) {
  try {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    pcl::PCLPointCloud2 blob;
    pcl::PCDReader reader;
    if (reader.read(path, blob) < 0) {
      say(err, errlen, "PCL cannot read it as a PCD file (corrupt header or data?)");
      return 1;
    }
    if (!has_field(blob, "x") || !has_field(blob, "y") || !has_field(blob, "z")) {
      say(err, errlen, "the cloud has no x, y, z fields");
      return 1;
    }
    pcl::PointCloud<pcl::PointXYZ> cloud;
    pcl::fromPCLPointCloud2(blob, cloud);
    *xyz = static_cast<float*>(std::malloc(sizeof(float) * 3 * (cloud.size() + 1)));
    if (!*xyz) {
      say(err, errlen, "out of memory");
      return 1;
    }
    long k = 0, bad = 0;
    for (const auto& p : cloud) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        ++bad;
        continue;
      }
      (*xyz)[3 * k] = p.x;
      (*xyz)[3 * k + 1] = p.y;
      (*xyz)[3 * k + 2] = p.z;
      ++k;
    }
    *n = k;
    *dropped = bad;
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

}  // extern "C"
