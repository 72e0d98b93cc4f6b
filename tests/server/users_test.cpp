// Named tokens on the real server: each job belongs to the token name that submitted it; a user
// sees, lists and cancels only their own (another's is 404, worded as an unknown id); an admin
// sees all; the ownership survives a restart; SIGHUP reloads the file, and an invalid file
// keeps the tokens in use.
#include "tests/server/server_support.h"

namespace {

using namespace tracevol_server_test;

const std::string kAlice = "alice-token-0123456789";
const std::string kBob = "bob-token-0123456789ab";
const std::string kRoot = "root-token-0123456789a";
const std::string kCarol = "carol-token-0123456789";

fs::path write_tokens(const fs::path& path, const std::string& text) {
    const fs::path tmp = path.string() + ".tmp";
    std::ofstream(tmp) << text;
    fs::permissions(tmp, fs::perms::owner_read | fs::perms::owner_write);
    fs::rename(tmp, path);  // whole, as an editor or a deploy would
    return path;
}

std::set<std::string> listed(httplib::Client& c) {
    std::set<std::string> ids;
    const json j = body(c.Get("/v1/jobs"));
    for (const json& job : j["jobs"]) ids.insert(job["id"].get<std::string>());
    return ids;
}

// The body of a 404 for `id`, with the id itself taken out, to compare two of them.
std::string not_found_shape(const httplib::Result& r, const std::string& id) {
    EXPECT_TRUE(r);
    if (!r) return "";
    EXPECT_EQ(r->status, 404) << r->body;
    std::string b = r->body;
    for (std::size_t at; (at = b.find(id)) != std::string::npos;) b.replace(at, id.size(), "ID");
    return b;
}

TEST_F(ServerTest, UsersSeeOnlyTheirOwnJobsAndAnAdminSeesAll) {
    const fs::path tokens = write_tokens(dir_ / "tokens",
                                         "# name token [admin]\n"
                                         "alice " +
                                             kAlice +
                                             "\n"
                                             "bob   " +
                                             kBob +
                                             "\n\n"
                                             "root  " +
                                             kRoot + " admin\n");
    Server s(dir_ / "data", {"--token-file", tokens.string()});
    auto alice = s.client(kAlice);
    auto bob = s.client(kBob);
    auto root = s.client(kRoot);
    // The same key from two users makes two jobs: a key is its user's own.
    const httplib::Headers key = {{"Idempotency-Key", "same-key"}};
    auto ra = alice.Post("/v1/jobs", key, kLinesOnly, "application/json");
    auto rb = bob.Post("/v1/jobs", key, kLinesOnly, "application/json");
    ASSERT_TRUE(ra && rb);
    ASSERT_EQ(ra->status, 202) << ra->body;
    ASSERT_EQ(rb->status, 202) << rb->body;
    const std::string a = json::parse(ra->body)["id"], b = json::parse(rb->body)["id"];
    EXPECT_NE(a, b);
    EXPECT_EQ(alice.Post("/v1/jobs", key, kLinesOnly, "application/json")->status, 200);
    wait_state(alice, a, {"succeeded"});
    wait_state(bob, b, {"succeeded"});

    EXPECT_EQ(listed(alice), (std::set<std::string>{a}));
    EXPECT_EQ(listed(bob), (std::set<std::string>{b}));
    EXPECT_EQ(listed(root), (std::set<std::string>{a, b}));
    EXPECT_EQ(body(root.Get("/v1/jobs/" + a))["state"], "succeeded");
    EXPECT_EQ(body(root.Get("/v1/jobs/" + a))["owner"], "alice");
    EXPECT_EQ(body(bob.Get("/v1/jobs/" + b))["owner"], "bob");

    // Bob on Alice's job: every route is the 404 of an id that does not exist.
    const std::string unknown = "0c5b1e2a-1111-4222-8333-444455556666";
    const std::string shape = not_found_shape(bob.Get("/v1/jobs/" + unknown), unknown);
    EXPECT_EQ(not_found_shape(bob.Get("/v1/jobs/" + a), a), shape);
    EXPECT_EQ(not_found_shape(bob.Delete("/v1/jobs/" + a), a), shape);
    for (const std::string route : {"/frames", "/frames/0", "/artifacts/report.json", "/archive"})
        EXPECT_EQ(bob.Get("/v1/jobs/" + a + route)->status, 404) << route;
    EXPECT_EQ(alice.Get("/v1/jobs/" + a + "/artifacts/report.json")->status, 200);
    EXPECT_EQ(root.Get("/v1/jobs/" + b + "/artifacts/report.json")->status, 200);
    EXPECT_EQ(s.client("not-a-token-of-this-server").Get("/v1/jobs")->status, 401);

    // A queued job of Alice's: Bob cannot cancel it, the admin can.
    const std::string slow = submit(alice, spec(400));
    EXPECT_EQ(bob.Delete("/v1/jobs/" + slow)->status, 404);
    const auto cancel = root.Delete("/v1/jobs/" + slow);
    ASSERT_TRUE(cancel);
    EXPECT_TRUE(cancel->status == 200 || cancel->status == 202) << cancel->body;
    wait_state(alice, slow, {"cancelled"});

    // Ownership is in the job store: a restart keeps it.
    s.stop(SIGTERM);
    s.start();
    auto bob2 = s.client(kBob);
    auto alice2 = s.client(kAlice);
    EXPECT_EQ(bob2.Get("/v1/jobs/" + a)->status, 404);
    EXPECT_EQ(listed(alice2), (std::set<std::string>{a, slow}));
    EXPECT_EQ(listed(bob2), (std::set<std::string>{b}));
}

// Polls until `c` gets `status` on GET /v1/jobs (the reload happens on the server's own time).
bool becomes(httplib::Client& c, int status) {
    const auto t0 = Clock::now();
    while (Clock::now() - t0 < std::chrono::seconds(10)) {
        auto r = c.Get("/v1/jobs");
        if (r && r->status == status) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
}

TEST_F(ServerTest, SighupReloadsTheTokensAndAnInvalidFileKeepsTheOldOnes) {
    const fs::path tokens =
        write_tokens(dir_ / "tokens", "alice " + kAlice + "\nbob " + kBob + "\n");
    Server s(dir_ / "data", {"--token-file", tokens.string()});
    auto alice = s.client(kAlice);
    auto bob = s.client(kBob);
    auto carol = s.client(kCarol);
    const std::string a = submit(alice, kLinesOnly);
    EXPECT_EQ(carol.Get("/v1/jobs")->status, 401);

    // Bob leaves, Carol comes, Alice becomes an admin.
    write_tokens(tokens, "alice " + kAlice + " admin\ncarol " + kCarol + "\n");
    ::kill(s.pid(), SIGHUP);
    EXPECT_TRUE(becomes(carol, 200)) << s.log();
    EXPECT_EQ(bob.Get("/v1/jobs")->status, 401);
    EXPECT_EQ(carol.Get("/v1/jobs/" + a)->status, 404);
    const std::string c = submit(carol, kLinesOnly);
    EXPECT_EQ(listed(alice), (std::set<std::string>{a, c}));
    EXPECT_NE(s.log().find("SIGHUP: reloaded 2 named tokens (1 admin)"), std::string::npos)
        << s.log();

    // A short token: the file is refused whole, the tokens in use stay, the log says why and
    // shows no token.
    write_tokens(tokens, "alice " + kAlice + "\ndave short\n");
    ::kill(s.pid(), SIGHUP);
    const auto t0 = Clock::now();
    while (s.log().find("kept the previous tokens") == std::string::npos &&
           Clock::now() - t0 < std::chrono::seconds(10))
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const std::string log = s.log();
    EXPECT_NE(log.find("kept the previous tokens"), std::string::npos) << log;
    EXPECT_NE(log.find(":line 2: the token of 'dave' must be at least 16 characters"),
              std::string::npos)
        << log;
    EXPECT_EQ(log.find(kAlice), std::string::npos);
    EXPECT_EQ(carol.Get("/v1/jobs")->status, 200);
    EXPECT_EQ(listed(alice), (std::set<std::string>{a, c}));  // still an admin
}

// Named tokens and the one-token format on the command line: a bad file stops the start.
TEST_F(ServerTest, AnInvalidTokenFileIsRefusedAtStartNamingTheLine) {
    const fs::path tokens =
        write_tokens(dir_ / "tokens", "alice " + kAlice + "\nalice " + kBob + "\n");
    const fs::path log = dir_ / "serve.log";
    const std::string cmd = std::string(TRACEVOL_BINARY) + " serve --port 0 --data-dir " +
                            (dir_ / "data").string() + " --token-file " + tokens.string() + " 2>" +
                            log.string();
    const int st = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 2) << st;
    EXPECT_NE(slurp(log).find(tokens.string() + ":line 2: the name 'alice' appears twice"),
              std::string::npos)
        << slurp(log);
    EXPECT_EQ(slurp(log).find(kBob), std::string::npos);
}

}  // namespace
