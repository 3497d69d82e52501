#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "imufuse/fusion/measurement_fusion.hpp"

using namespace imufuse::fusion;

namespace {

double weight_sum(const ChannelFusion& f) {
  double s = 0;
  for (double w : f.weights()) s += w;
  return s;
}

}  // namespace

TEST(MeasurementFusion, WeightsSumToOneForEverySubset) {
  const double r[16] = {1.0, 0, 0, 0, 0, 2.0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 3.0};
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(4, r, false));
  const double z[4] = {1, 2, 3, 4};
  for (std::uint32_t mask = 1; mask < 16; ++mask) {
    double zt, rt;
    ASSERT_TRUE(f.fuse(z, mask, zt, rt));
    EXPECT_NEAR(weight_sum(f), 1.0, 1e-15) << "mask " << mask;
  }
}

TEST(MeasurementFusion, FullCovarianceWeightsSumToOne) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Random();
  Eigen::Matrix4d r = a * a.transpose() + Eigen::Matrix4d::Identity();
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(4, r.data(), true));
  const double z[4] = {1, 2, 3, 4};
  for (std::uint32_t mask = 1; mask < 16; ++mask) {
    double zt, rt;
    ASSERT_TRUE(f.fuse(z, mask, zt, rt));
    EXPECT_NEAR(weight_sum(f), 1.0, 1e-12);
  }
}

// The core solves r_S x = 1 by its own Cholesky (fusion/src/cholesky.hpp);
// Eigen's LDLT here is the reference: w = x / (1' x) on every subset.
TEST(MeasurementFusion, FullCovarianceWeightsAreTheGlsWeights) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Random(6, 6);
  Eigen::MatrixXd r = a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(6, 6);
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> rm = r;
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(6, rm.data(), true));
  const double z[6] = {1, 2, 3, 4, 5, 6};
  for (std::uint32_t mask = 1; mask < 64; ++mask) {
    double zt, rt;
    ASSERT_TRUE(f.fuse(z, mask, zt, rt));
    std::vector<int> idx;
    for (int i = 0; i < 6; ++i)
      if (mask >> i & 1u) idx.push_back(i);
    const int k = static_cast<int>(idx.size());
    Eigen::MatrixXd rs(k, k);
    for (int p = 0; p < k; ++p)
      for (int q = 0; q < k; ++q) rs(p, q) = r(idx[p], idx[q]);
    const Eigen::VectorXd x = rs.ldlt().solve(Eigen::VectorXd::Ones(k));
    EXPECT_NEAR(rt, 1 / x.sum(), 1e-12 * rt) << mask;
    for (int p = 0; p < k; ++p) EXPECT_NEAR(f.weights()[idx[p]], x(p) / x.sum(), 1e-10) << mask << " " << p;
  }
}

TEST(MeasurementFusion, EqualVarianceGivesPlainMean) {
  const double r[9] = {0.3, 0, 0, 0, 0.3, 0, 0, 0, 0.3};
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(3, r, false));
  const double z[3] = {1.0, 2.0, 6.0};
  double zt, rt;
  ASSERT_TRUE(f.fuse(z, 0b111, zt, rt));
  EXPECT_DOUBLE_EQ(zt, 3.0);
  EXPECT_DOUBLE_EQ(rt, 0.1);
}

TEST(MeasurementFusion, EquicorrelatedFullRGivesPlainMean) {
  // Equal variances and one common correlation: by symmetry the GLS weights are equal.
  Eigen::Matrix3d r;
  r << 1, 0.4, 0.4, 0.4, 1, 0.4, 0.4, 0.4, 1;
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(3, r.data(), true));
  const double z[3] = {1.0, 2.0, 6.0};
  double zt, rt;
  ASSERT_TRUE(f.fuse(z, 0b111, zt, rt));
  EXPECT_NEAR(zt, 3.0, 1e-12);
  EXPECT_NEAR(rt, (3 + 6 * 0.4) / 9.0, 1e-12);  // variance of the mean
}

TEST(MeasurementFusion, ExcludedSensorIsReweighted) {
  const double r[9] = {1.0, 0, 0, 0, 4.0, 0, 0, 0, 2.0};
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(3, r, false));
  const double z[3] = {10.0, 100.0, 40.0};
  double zt, rt;
  ASSERT_TRUE(f.fuse(z, 0b101, zt, rt));  // sensor 1 out
  // Inverse-variance weights over {0, 2}: 1/1 and 1/2 -> 2/3, 1/3.
  EXPECT_NEAR(f.weights()[0], 2.0 / 3.0, 1e-15);
  EXPECT_EQ(f.weights()[1], 0.0);
  EXPECT_NEAR(f.weights()[2], 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(zt, 20.0, 1e-12);
  EXPECT_NEAR(rt, 2.0 / 3.0, 1e-15);
}

TEST(MeasurementFusion, WeightsRecomputedOnlyWhenSetOrRChanges) {
  const double r[4] = {1.0, 0, 0, 2.0};
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(2, r, false));
  const double z[2] = {0, 1};
  double zt, rt;
  for (int k = 0; k < 100; ++k) f.fuse(z, 0b11, zt, rt);
  EXPECT_EQ(f.recomputations(), 1u);
  f.fuse(z, 0b01, zt, rt);
  f.fuse(z, 0b01, zt, rt);
  EXPECT_EQ(f.recomputations(), 2u);
  f.fuse(z, 0b11, zt, rt);
  EXPECT_EQ(f.recomputations(), 3u);
  ASSERT_TRUE(f.set_covariance(2, r, false));
  f.fuse(z, 0b11, zt, rt);
  EXPECT_EQ(f.recomputations(), 4u);
}

TEST(MeasurementFusion, EmptySetGivesNoOutput) {
  const double r[1] = {1.0};
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(1, r, false));
  const double z[1] = {5};
  double zt = -1, rt = -1;
  EXPECT_FALSE(f.fuse(z, 0, zt, rt));
}

TEST(MeasurementFusion, RejectsInvalidCovariance) {
  ChannelFusion f;
  const double neg[4] = {1.0, 0, 0, -1.0};
  EXPECT_FALSE(f.set_covariance(2, neg, false));
  const double not_pd[4] = {1.0, 2.0, 2.0, 1.0};
  EXPECT_FALSE(f.set_covariance(2, not_pd, true));
  const double asym[4] = {1.0, 0.5, 0.1, 1.0};
  EXPECT_FALSE(f.set_covariance(2, asym, true));
  EXPECT_FALSE(f.set_covariance(0, neg, false));
  EXPECT_FALSE(f.set_covariance(9, neg, false));
}

// On data drawn with a correlated R the fused variance is the GLS bound
// (1' R^-1 1)^-1, while the plain mean is worse.
TEST(MeasurementFusion, CorrelatedRReachesGlsVarianceOnSimulatedData) {
  Eigen::Matrix4d r;
  r << 1.0, 0.5, 0.2, 0.1,  //
      0.5, 2.0, 0.3, 0.2,   //
      0.2, 0.3, 1.5, 0.6,   //
      0.1, 0.2, 0.6, 4.0;
  const double bound = 1.0 / (Eigen::Vector4d::Ones().transpose() * r.inverse() * Eigen::Vector4d::Ones())(0);
  Eigen::Matrix4d l = r.llt().matrixL();
  ChannelFusion f;
  ASSERT_TRUE(f.set_covariance(4, r.data(), true));
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g;
  const int n = 400000;
  double sum = 0, sum2 = 0, msum = 0, msum2 = 0;
  for (int k = 0; k < n; ++k) {
    Eigen::Vector4d e(g(rng), g(rng), g(rng), g(rng));
    Eigen::Vector4d z = Eigen::Vector4d::Constant(7.0) + l * e;
    double zt, rt;
    ASSERT_TRUE(f.fuse(z.data(), 0xf, zt, rt));
    sum += zt;
    sum2 += zt * zt;
    double m = z.mean();
    msum += m;
    msum2 += m * m;
  }
  const double var = sum2 / n - (sum / n) * (sum / n);
  const double mvar = msum2 / n - (msum / n) * (msum / n);
  EXPECT_NEAR(f.fused_variance(), bound, 1e-12);
  EXPECT_NEAR(var / bound, 1.0, 0.02);       // SPEC §8: <= 1.05x
  EXPECT_GT(mvar / bound, 1.2);              // the mean is clearly worse here
  EXPECT_NEAR(sum / n, 7.0, 0.01);           // unbiased
}
