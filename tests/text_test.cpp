#include "raycurve/text.hpp"

#include <catch2/catch.hpp>

#include <string>
#include <vector>

using namespace raycurve;

TEST_CASE("split keeps empty pieces and the text between every separator", "[text]") {
  using V = std::vector<std::string>;
  CHECK(split("a,,b", ',') == V{"a", "", "b"});
  CHECK(split("", ',') == V{""});
  CHECK(split(",", ',') == V{"", ""});
  CHECK(split("abc", ',') == V{"abc"});
  CHECK(split("L1=32K:8:64", ':') == V{"L1=32K", "8", "64"});
  // Every piece joined back with the separator gives the text again.
  for (const std::string s : {"x,y,z", ",,", "a,", ",a", "no separator"}) {
    const auto parts = split(s, ',');
    std::string back = parts[0];
    for (size_t i = 1; i < parts.size(); ++i) back.append(",").append(parts[i]);
    CHECK(back == s);
  }
}

TEST_CASE("shown writes every byte outside printable ASCII in hex and cuts long text", "[text]") {
  CHECK(shown("plain text") == "plain text");
  CHECK(shown(std::string("a\0b", 3)) == "a\\x00b");
  CHECK(shown("\x1b[31m\x7f\xc3\xa9") == "\\x1b[31m\\x7f\\xc3\\xa9");
  CHECK(shown(std::string(50, 'x')) == std::string(40, 'x') + "...");
  CHECK(shown("abcdef", 3) == "abc...");
  CHECK(shown("abc", 3) == "abc");
}

TEST_CASE("one_line makes breaks spaces, escapes other control bytes and passes UTF-8", "[text]") {
  CHECK(one_line("two\nlines\r\tand a tab") == "two lines  and a tab");
  CHECK(one_line("bo\x1b[31mgus") == "bo\\x1b[31mgus");
  CHECK(one_line("\x7f") == "\\x7f");
  CHECK(one_line("caf\xc3\xa9") == "caf\xc3\xa9");
  CHECK(one_line("trailing break\n\n") == "trailing break");
  CHECK(one_line("") == "");
}

TEST_CASE("parse_shard takes I/N of plain whole numbers with I below N, and nothing else", "[text]") {
  const auto s = parse_shard("3/8");
  REQUIRE(s);
  CHECK(s->index == 3);
  CHECK(s->count == 8);
  CHECK(parse_shard("0/1"));
  CHECK(parse_shard("99999/100000")->index == 99999);
  for (const char* bad : {"", "/", "1", "1/", "/2", "2/2", "3/2", "1/0", "-1/2", "+1/2", "1/+2", " 1/2",
                          "1/2 ", "1/2x", "1x/2", "1/2/3", "0x1/2", "1.0/2", "18446744073709551616/2"}) {
    INFO(bad);
    CHECK_FALSE(parse_shard(bad));
  }
}
