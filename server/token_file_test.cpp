#include "server/token_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

class TokenFileTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("tracevol_token_file_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string write(const std::string& text) {
        const fs::path p = dir_ / "tokens";
        std::ofstream(p) << text;
        return p.string();
    }
    // The message of the Error that reading `text` throws ("" if none).
    std::string refusal(const std::string& text) {
        try {
            read_token_file(write(text));
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
            return e.what();
        }
        return "";
    }
    fs::path dir_;
};

TEST_F(TokenFileTest, OneTokenOnItsLineIsTheFormatFromBeforeNames) {
    const TokenTable t = read_token_file(write("  0123456789abcdef0123 \n"));
    EXPECT_FALSE(t.named);
    ASSERT_EQ(t.entries.size(), 1u);
    EXPECT_EQ(t.entries[0].name, "");
    EXPECT_EQ(t.entries[0].token, "0123456789abcdef0123");
    EXPECT_TRUE(t.find("0123456789abcdef0123"));
    EXPECT_FALSE(t.find("0123456789abcdef012"));
    EXPECT_FALSE(t.find(""));
}

TEST_F(TokenFileTest, NamedTokensWithAdminsCommentsAndBlankLines) {
    const TokenTable t = read_token_file(
        write("# lab tokens\nalice aaaaaaaaaaaaaaaaaaaa\n\n  bob\tbbbbbbbbbbbbbbbbbbbb admin\n"));
    EXPECT_TRUE(t.named);
    ASSERT_EQ(t.entries.size(), 2u);
    EXPECT_EQ(t.find("aaaaaaaaaaaaaaaaaaaa")->name, "alice");
    EXPECT_FALSE(t.find("aaaaaaaaaaaaaaaaaaaa")->admin);
    EXPECT_EQ(t.find("bbbbbbbbbbbbbbbbbbbb")->name, "bob");
    EXPECT_TRUE(t.find("bbbbbbbbbbbbbbbbbbbb")->admin);
    EXPECT_FALSE(t.find("alice"));
}

TEST_F(TokenFileTest, BadFilesAreRefusedNamingTheLineAndShowingNoToken) {
    const std::string a = "alice aaaaaaaaaaaaaaaaaaaa\n";
    EXPECT_NE(refusal("").find("holds no token"), std::string::npos);
    EXPECT_NE(refusal("short\n").find(":line 1: the token must be at least 16"), std::string::npos);
    EXPECT_NE(refusal(a + "bob short\n").find(":line 2: the token of 'bob' must be at least 16"),
              std::string::npos);
    EXPECT_NE(refusal(a + "bob bbbbbbbbbbbbbbbbbbbb root\n").find("may only be 'admin'"),
              std::string::npos);
    EXPECT_NE(refusal(a + "alice cccccccccccccccccccc\n").find("'alice' appears twice"),
              std::string::npos);
    const std::string twice = refusal(a + "bob aaaaaaaaaaaaaaaaaaaa\n");
    EXPECT_NE(twice.find(":line 2: the token of 'bob' is also another name's"), std::string::npos)
        << twice;
    EXPECT_EQ(twice.find("aaaaaaaaaaaa"), std::string::npos) << twice;
    EXPECT_NE(refusal(a + "b/ob bbbbbbbbbbbbbbbbbbbb\n").find("a name is"), std::string::npos);
    EXPECT_NE(refusal(a + "lonely\n").find(":line 2: expected 'name token'"), std::string::npos);
    EXPECT_NE(refusal(a + "x y z w\n").find("4 words"), std::string::npos);
    try {
        read_token_file((dir_ / "missing").string());
        ADD_FAILURE();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Io);
    }
}

}  // namespace
}  // namespace tracevol
