#include "core/error.h"

#include <gtest/gtest.h>

namespace kvp {
namespace {

TEST(Error, MessageCarriesFileLineColumn) {
  ParseError e("expected ')', found ','", Location{"domain.kvp", 3, 14, {}});
  EXPECT_STREQ(e.what(), "domain.kvp:3:14: expected ')', found ','");
  EXPECT_EQ(e.code(), ErrorCode::kParse);
  EXPECT_EQ(e.message(), "expected ')', found ','");
  EXPECT_EQ(e.where().line, 3);
}

TEST(Error, MessageCarriesJsonPath) {
  ValidationError e("expected 7 numbers, got 6", Location{"scene.json", 0, 0, "objects[3].pose"});
  EXPECT_STREQ(e.what(), "scene.json: objects[3].pose: expected 7 numbers, got 6");
  ValidationError bare("bad", Location{{}, 0, 0, "limits.max_nodes"});
  EXPECT_STREQ(bare.what(), "limits.max_nodes: bad");
}

TEST(Error, NoLocationMeansPlainMessage) {
  NotFoundError e("no such plan");
  EXPECT_TRUE(e.where().empty());
  EXPECT_STREQ(e.what(), "no such plan");
}

TEST(Error, CodesHaveStableNames) {
  EXPECT_STREQ(toString(ErrorCode::kParse), "parse");
  EXPECT_STREQ(toString(ErrorCode::kType), "type");
  EXPECT_STREQ(toString(ErrorCode::kNotFound), "not_found");
  EXPECT_STREQ(toString(ErrorCode::kInternal), "internal");
}

TEST(Error, HierarchyIsCatchableAsBase) {
  try {
    throw TypeError("arity mismatch", Location{"d.kvp", 1, 2, {}});
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kType);
    return;
  }
  FAIL() << "TypeError was not caught as kvp::Error";
}

TEST(Error, AssertThrowsInternal) {
  EXPECT_THROW(KVP_ASSERT(1 + 1 == 3, "arithmetic"), Error);
  EXPECT_NO_THROW(KVP_ASSERT(true, "fine"));
}

}  // namespace
}  // namespace kvp
