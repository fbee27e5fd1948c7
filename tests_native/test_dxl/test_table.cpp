// XH430 control table: every entry of dynamixel-xh430.md with its address,
// size, sign, area and access; value packing; baud register mapping.
#include <gtest/gtest.h>

#include <string>

#include "dxl_table.h"

namespace x = dxl::xh430;

namespace {
struct Want {
  const dxl::Entry* e;
  uint16_t addr;
  uint8_t size;
  bool is_signed;
  dxl::Area area;
  bool writable;
};
}  // namespace

// The two tables of the spec, typed in again here.
TEST(DxlTable, EverySpecEntry) {
  const Want want[] = {
      {&x::MODEL_NUMBER, 0, 2, false, dxl::EEPROM, false},
      {&x::FIRMWARE_VERSION, 6, 1, false, dxl::EEPROM, false},
      {&x::ID, 7, 1, false, dxl::EEPROM, true},
      {&x::BAUD_RATE, 8, 1, false, dxl::EEPROM, true},
      {&x::RETURN_DELAY_TIME, 9, 1, false, dxl::EEPROM, true},
      {&x::DRIVE_MODE, 10, 1, false, dxl::EEPROM, true},
      {&x::OPERATING_MODE, 11, 1, false, dxl::EEPROM, true},
      {&x::HOMING_OFFSET, 20, 4, true, dxl::EEPROM, true},
      {&x::MOVING_THRESHOLD, 24, 4, false, dxl::EEPROM, true},
      {&x::TEMPERATURE_LIMIT, 31, 1, false, dxl::EEPROM, true},
      {&x::MAX_VOLTAGE_LIMIT, 32, 2, false, dxl::EEPROM, true},
      {&x::MIN_VOLTAGE_LIMIT, 34, 2, false, dxl::EEPROM, true},
      {&x::VELOCITY_LIMIT, 44, 4, false, dxl::EEPROM, true},
      {&x::MAX_POSITION_LIMIT, 48, 4, false, dxl::EEPROM, true},
      {&x::MIN_POSITION_LIMIT, 52, 4, false, dxl::EEPROM, true},
      {&x::SHUTDOWN, 63, 1, false, dxl::EEPROM, true},
      {&x::TORQUE_ENABLE, 64, 1, false, dxl::RAM, true},
      {&x::LED, 65, 1, false, dxl::RAM, true},
      {&x::STATUS_RETURN_LEVEL, 68, 1, false, dxl::RAM, true},
      {&x::REGISTERED_INSTRUCTION, 69, 1, false, dxl::RAM, false},
      {&x::HARDWARE_ERROR_STATUS, 70, 1, false, dxl::RAM, false},
      {&x::BUS_WATCHDOG, 98, 1, true, dxl::RAM, true},
      {&x::GOAL_VELOCITY, 104, 4, true, dxl::RAM, true},
      {&x::PROFILE_ACCELERATION, 108, 4, false, dxl::RAM, true},
      {&x::PROFILE_VELOCITY, 112, 4, false, dxl::RAM, true},
      {&x::GOAL_POSITION, 116, 4, true, dxl::RAM, true},
      {&x::REALTIME_TICK, 120, 2, false, dxl::RAM, false},
      {&x::MOVING, 122, 1, false, dxl::RAM, false},
      {&x::MOVING_STATUS, 123, 1, false, dxl::RAM, false},
      {&x::PRESENT_CURRENT, 126, 2, true, dxl::RAM, false},
      {&x::PRESENT_VELOCITY, 128, 4, true, dxl::RAM, false},
      {&x::PRESENT_POSITION, 132, 4, true, dxl::RAM, false},
      {&x::VELOCITY_TRAJECTORY, 136, 4, true, dxl::RAM, false},
      {&x::POSITION_TRAJECTORY, 140, 4, true, dxl::RAM, false},
      {&x::PRESENT_INPUT_VOLTAGE, 144, 2, false, dxl::RAM, false},
      {&x::PRESENT_TEMPERATURE, 146, 1, false, dxl::RAM, false},
  };
  for (const Want& w : want) {
    SCOPED_TRACE(w.e->name);
    EXPECT_EQ(w.addr, w.e->address);
    EXPECT_EQ(w.size, w.e->size);
    EXPECT_EQ(w.is_signed, w.e->is_signed);
    EXPECT_EQ(w.area, w.e->area);
    EXPECT_EQ(w.writable, w.e->writable);
    // and it is listed in ALL
    bool listed = false;
    for (size_t i = 0; i < x::ALL_COUNT; ++i) listed |= x::ALL[i] == w.e;
    EXPECT_TRUE(listed);
  }
  EXPECT_EQ(1010, x::MODEL_XH430_W210);
}

TEST(DxlTable, AllSortedNoOverlapAreasSplitAt64) {
  ASSERT_GE(x::ALL_COUNT, 36u);
  for (size_t i = 0; i < x::ALL_COUNT; ++i) {
    const dxl::Entry& e = *x::ALL[i];
    SCOPED_TRACE(e.name);
    EXPECT_TRUE(e.size == 1 || e.size == 2 || e.size == 4);
    EXPECT_EQ(e.address < 64 ? dxl::EEPROM : dxl::RAM, e.area);
    EXPECT_LE(e.address + e.size, 148);
    if (e.address < 64) {
      EXPECT_LE(e.address + e.size, 64);  // no entry spans the areas
    }
    if (i > 0) {
      EXPECT_GE(e.address, x::ALL[i - 1]->address + x::ALL[i - 1]->size);
    }
    ASSERT_NE(nullptr, e.name);
    EXPECT_EQ(&e, x::find_by_name(e.name));
    EXPECT_EQ(&e, x::find_by_address(e.address));
  }
}

TEST(DxlTable, LookUpByNameAndAddress) {
  EXPECT_EQ(&x::GOAL_POSITION, x::find_by_name("goal_position"));
  EXPECT_EQ(&x::GOAL_POSITION, x::find_by_name("GOAL POSITION"));
  EXPECT_EQ(nullptr, x::find_by_name("goal positio"));
  EXPECT_EQ(nullptr, x::find_by_name("goal positionx"));
  EXPECT_EQ(nullptr, x::find_by_name(nullptr));
  EXPECT_EQ(&x::PRESENT_POSITION, x::find_by_address(132));
  EXPECT_EQ(nullptr, x::find_by_address(133));  // inside an entry, not its start
}

TEST(DxlTable, PutGetLittleEndianAndSignExtension) {
  uint8_t b[4];
  dxl::put_value(x::GOAL_POSITION, 0x01020304, b);
  EXPECT_EQ(0x04, b[0]);
  EXPECT_EQ(0x01, b[3]);
  EXPECT_EQ(0x01020304, dxl::get_value(x::GOAL_POSITION, b));
  dxl::put_value(x::PRESENT_POSITION, -1000, b);
  EXPECT_EQ(-1000, dxl::get_value(x::PRESENT_POSITION, b));
  const uint8_t ffff[4] = {0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(-1, dxl::get_value(x::PRESENT_CURRENT, ffff));   // signed 2 bytes
  EXPECT_EQ(65535, dxl::get_value(x::PRESENT_INPUT_VOLTAGE, ffff));  // unsigned 2 bytes
  EXPECT_EQ(-1, dxl::get_value(x::BUS_WATCHDOG, ffff));     // the watchdog-fired value
  EXPECT_EQ(255, dxl::get_value(x::LED, ffff));
  const uint8_t c[2] = {0x00, 0x80};
  EXPECT_EQ(-32768, dxl::get_value(x::PRESENT_CURRENT, c));
  uint8_t one[4] = {0xAA, 0xAA, 0xAA, 0xAA};
  dxl::put_value(x::TORQUE_ENABLE, 1, one);
  EXPECT_EQ(1, one[0]);
  EXPECT_EQ(0xAA, one[1]);  // writes exactly size bytes
}

TEST(DxlTable, ValueFits) {
  EXPECT_TRUE(dxl::value_fits(x::LED, 255));
  EXPECT_FALSE(dxl::value_fits(x::LED, 256));
  EXPECT_FALSE(dxl::value_fits(x::LED, -1));
  EXPECT_TRUE(dxl::value_fits(x::BUS_WATCHDOG, -1));
  EXPECT_FALSE(dxl::value_fits(x::BUS_WATCHDOG, 128));
  EXPECT_TRUE(dxl::value_fits(x::GOAL_CURRENT, -32768));
  EXPECT_FALSE(dxl::value_fits(x::GOAL_CURRENT, 32768));
  EXPECT_TRUE(dxl::value_fits(x::GOAL_POSITION, -1048575));
  EXPECT_FALSE(dxl::value_fits(x::PROFILE_VELOCITY, -1));
  EXPECT_TRUE(dxl::value_fits(x::PROFILE_VELOCITY, 32767));
}

TEST(DxlTable, BaudRegister) {
  const uint32_t rates[8] = {9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000};
  for (int r = 0; r < 8; ++r) {
    EXPECT_EQ(rates[r], dxl::baud_from_register((uint8_t)r));
    EXPECT_EQ(r, dxl::baud_register(rates[r]));
  }
  EXPECT_EQ(0u, dxl::baud_from_register(8));
  EXPECT_EQ(0u, dxl::baud_from_register(255));
  EXPECT_EQ(-1, dxl::baud_register(38400));
  EXPECT_EQ(-1, dxl::baud_register(0));
}
