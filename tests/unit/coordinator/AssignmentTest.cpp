/// @brief Proportional contiguous splits: exact analytic cases and properties over random weights.
#include "lightbox/coordinator/Assignment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <random>

using namespace lightbox::coordinator;

TEST(Assignment, EqualWeightsSplitEvenlyEarlierNodesTakeTheRemainder) {
    EXPECT_EQ(splitProportional(96, {1, 1}), (std::vector<int>{48, 48}));
    EXPECT_EQ(splitProportional(96, {1, 1, 1}), (std::vector<int>{32, 32, 32}));
    EXPECT_EQ(splitProportional(96, {2, 2, 2, 2, 2}), (std::vector<int>{20, 19, 19, 19, 19}));
}

TEST(Assignment, ProportionalToSpeed) {
    // Speeds 1/3 and 1 (tile times 3 ms and 1 ms): quotas 24 and 72 exactly.
    EXPECT_EQ(splitProportional(96, {1.0 / 3, 1.0}), (std::vector<int>{24, 72}));
    // Quotas 96/7 * {1,2,4} = 13.71, 27.43, 54.86: floors 13, 27, 54 leave 2 for the largest
    // remainders (0.86 and 0.71).
    EXPECT_EQ(splitProportional(96, {1, 2, 4}), (std::vector<int>{14, 27, 55}));
}

TEST(Assignment, EveryNodeKeepsAtLeastOneImage) {
    const auto c = splitProportional(10, {1000, 1, 1});
    EXPECT_EQ(c, (std::vector<int>{8, 1, 1}));
    EXPECT_EQ(splitProportional(2, {1, 1, 1}), (std::vector<int>{1, 1, 0}));
}

TEST(Assignment, RandomWeightsStayWithinOneOfTheirQuota) {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 500; ++trial) {
        const int n = 1 + int(rng() % 8);
        const int images = n + int(rng() % 200);
        std::vector<double> w(n);
        for (auto& x : w) x = std::uniform_real_distribution<>(0.05, 10)(rng);
        const auto c = splitProportional(images, w);
        ASSERT_EQ(int(c.size()), n);
        EXPECT_EQ(std::accumulate(c.begin(), c.end(), 0), images);
        const double sum = std::accumulate(w.begin(), w.end(), 0.0);
        bool allQuotasAtLeastOne = true;
        for (int i = 0; i < n; ++i) allQuotasAtLeastOne &= images * w[i] / sum >= 1;
        for (int i = 0; i < n; ++i) {
            EXPECT_GE(c[i], 1);
            if (allQuotasAtLeastOne) {
                EXPECT_LT(std::abs(c[i] - images * w[i] / sum), 1.0);
            }
        }
    }
}

TEST(Assignment, ContiguousRangesCoverEveryImageOnceInOrder) {
    std::vector<int> images{5, 6, 7, 9, 11};
    const auto runs = contiguousRanges(images, {2, 0, 3});
    ASSERT_EQ(runs.size(), 3u);
    EXPECT_EQ(runs[0], (std::vector<int>{5, 6}));
    EXPECT_TRUE(runs[1].empty());
    EXPECT_EQ(runs[2], (std::vector<int>{7, 9, 11}));
    EXPECT_THROW(contiguousRanges(images, {2, 2}), std::invalid_argument);
}

TEST(Assignment, PredictedFrameTimeIsTheSlowestNode) {
    EXPECT_DOUBLE_EQ(predictedFrameMs({48, 48}, {3, 1}), 144);
    EXPECT_DOUBLE_EQ(predictedFrameMs({24, 72}, {3, 1}), 72);
}
