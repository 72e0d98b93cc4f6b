#include "jobs/store/uuid.h"

#include <gtest/gtest.h>

#include <string>
#include <unordered_set>

namespace tracevol {
namespace {

bool is_lower_hex(char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); }

TEST(Uuid, HasTheLowercase8_4_4_4_12Form) {
    const std::string u = random_uuid();
    ASSERT_EQ(u.size(), 36u);
    for (std::size_t i = 0; i < u.size(); ++i) {
        if (i == 8 || i == 13 || i == 18 || i == 23) {
            EXPECT_EQ(u[i], '-') << u;
        } else {
            EXPECT_TRUE(is_lower_hex(u[i])) << u << " at " << i;
        }
    }
}

TEST(Uuid, HasVersion4AndTheRfc4122Variant) {
    // Over many draws, so that a variant nibble left random would show (it is 8-b by chance
    // only a quarter of the time).
    for (int i = 0; i < 200; ++i) {
        const std::string u = random_uuid();
        EXPECT_EQ(u[14], '4') << u;
        EXPECT_NE(std::string("89ab").find(u[19]), std::string::npos) << u;
        EXPECT_TRUE(is_uuid(u)) << u;
    }
}

TEST(Uuid, TenThousandAreDistinct) {
    std::unordered_set<std::string> seen;
    for (int i = 0; i < 10000; ++i) seen.insert(random_uuid());
    EXPECT_EQ(seen.size(), 10000u);
}

TEST(Uuid, TheRandomBitsAllVary) {
    // Every one of the 122 random bits should take both values across 200 draws (a stuck bit
    // would do so with probability 2^-199): catches a byte left zero or a copying slip.
    std::string all_or(36, '0'), all_and(36, 'f');
    auto nibble = [](char c) { return c <= '9' ? c - '0' : c - 'a' + 10; };
    std::string hex = "0123456789abcdef";
    for (int i = 0; i < 200; ++i) {
        const std::string u = random_uuid();
        for (std::size_t j = 0; j < u.size(); ++j) {
            if (u[j] == '-') continue;
            all_or[j] = hex[nibble(all_or[j]) | nibble(u[j])];
            all_and[j] = hex[nibble(all_and[j]) & nibble(u[j])];
        }
    }
    for (std::size_t j = 0; j < 36; ++j) {
        if (j == 8 || j == 13 || j == 18 || j == 23) continue;
        if (j == 14) {  // version: exactly 4
            EXPECT_EQ(all_or[j], '4');
            EXPECT_EQ(all_and[j], '4');
        } else if (j == 19) {  // variant: top bits 10, the low two random
            EXPECT_EQ(all_or[j], 'b');
            EXPECT_EQ(all_and[j], '8');
        } else {
            EXPECT_EQ(all_or[j], 'f') << "position " << j;
            EXPECT_EQ(all_and[j], '0') << "position " << j;
        }
    }
}

TEST(Uuid, IsUuidAcceptsOnlyTheExactForm) {
    EXPECT_TRUE(is_uuid("0f8fad5b-d9cb-469f-a165-70867728950e"));
    EXPECT_TRUE(is_uuid("00000000-0000-4000-8000-000000000000"));

    EXPECT_FALSE(is_uuid("0F8FAD5B-D9CB-469F-A165-70867728950E"));  // upper case
    EXPECT_FALSE(is_uuid("0f8fad5b-d9cb-469f-a165-70867728950E"));  // one upper-case digit
    EXPECT_FALSE(is_uuid(""));
    EXPECT_FALSE(is_uuid("0f8fad5b-d9cb-469f-a165-70867728950"));    // 35 characters
    EXPECT_FALSE(is_uuid("0f8fad5b-d9cb-469f-a165-70867728950e0"));  // 37 characters
    EXPECT_FALSE(is_uuid("0f8fad5bd9cb469fa16570867728950e"));       // no hyphens
    EXPECT_FALSE(is_uuid("{0f8fad5b-d9cb-469f-a165-70867728950e}"));
    EXPECT_FALSE(is_uuid("0f8fad5b-d9cb-469f-a165-70867728950g"));  // not hex
    EXPECT_FALSE(is_uuid("0f8fad5b-d9cb4469f-a165-70867728950e"));  // hyphen moved
    EXPECT_FALSE(is_uuid("0f8fad5b-d9cb-169f-a165-70867728950e"));  // version 1
    EXPECT_FALSE(is_uuid("0f8fad5b-d9cb-469f-c165-70867728950e"));  // not the RFC variant
    EXPECT_FALSE(is_uuid("../x"));
    EXPECT_FALSE(is_uuid("../../../../../../../../../etc/passwd"));
    EXPECT_FALSE(is_uuid(std::string_view("0f8fad5b-d9cb-469f-a165-70867728950\0", 36)));
}

}  // namespace
}  // namespace tracevol
