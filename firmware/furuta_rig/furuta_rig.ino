// furuta_rig.ino - firmware of furutalab's open-hardware serial rig (Teensy 4.x or any Arduino with two
// quadrature encoders and a current-mode motor driver). It speaks the protocol of furutalab/hw/protocol.py
// (docs/hardware.md): every 1 ms it samples both encoders and sends a SAMPLE frame; it applies the newest valid
// COMMAND frame; with no valid command for WATCHDOG_MS it disables the amplifier.
//
// Frame: A5 5A | len | type | seq (u16) | payload | crc16 (CCITT-FALSE over len..payload), little-endian.
//   SAMPLE  (0x81): u32 t_us, i32 arm counts, i32 pendulum counts, i16 current mA, u16 status, u16 last cmd seq
//   COMMAND (0x01): u8 mode (0 off, 1 current mA, 2 voltage mV, 3 duty/32767), i16 value, u8 flags (bit0 enable)
//   ZERO    (0x02): zero both encoders (the pendulum hanging at rest), answer with a SAMPLE
//
// Wiring (change the pins below): arm encoder A/B on 2/3, pendulum encoder A/B on 4/5, driver PWM on 9 (its
// command is the current set point), direction on 8, enable on 7 (active high), current sense on A0.

#include <Encoder.h>  // PJRC's quadrature encoder library

// On-board control: export a controller next to this sketch (furutalab export --controller ofsmc_do --rig
// paper-rig --precision float32 --out firmware/furuta_rig) and build with ONBOARD_CONTROLLER defined. The board
// then closes the 1 kHz loop itself and the host only logs: the SAMPLE frames carry the measured current, and
// the host's COMMAND frames only enable (bit 0) or disable the amplifier; their value is ignored.
// #define ONBOARD_CONTROLLER
#ifdef ONBOARD_CONTROLLER
extern "C" {
#include "furuta_ctrl.h"
}
static furuta_ctrl_state ctrl;
static const float COUNTS_PER_REV = 4096.0f, K_T = 0.5f;  // encoder counts, driver torque constant [N m/A]
#endif

static const int PIN_PWM = 9, PIN_DIR = 8, PIN_EN = 7, PIN_ISENSE = A0;
static const float MAX_MA = 8000.0f;          // the driver's full-scale current [mA]
static const float ISENSE_MA_PER_COUNT = 8.0f; // current-sense calibration
static const uint32_t PERIOD_US = 1000, WATCHDOG_MS = 50;
enum { STATUS_ENABLED = 1, STATUS_WATCHDOG = 2, STATUS_FAULT = 4, STATUS_ESTOP = 8, STATUS_STALE_CMD = 16 };

static Encoder arm(2, 3), pend(4, 5);
static uint16_t tx_seq = 0, last_cmd_seq = 0;
static bool have_cmd = false, enabled = false, watchdog = false;
static int16_t cmd_ma = 0;
static uint32_t t_last_cmd = 0, t_next = 0;

static uint16_t crc16(const uint8_t *d, size_t n) {
  uint16_t c = 0xFFFF;
  while (n--) {
    c ^= (uint16_t)(*d++) << 8;
    for (int i = 0; i < 8; i++) c = (c & 0x8000) ? (uint16_t)((c << 1) ^ 0x1021) : (uint16_t)(c << 1);
  }
  return c;
}

static void put16(uint8_t *p, uint16_t v) { p[0] = v & 0xFF; p[1] = v >> 8; }
static void put32(uint8_t *p, uint32_t v) { for (int i = 0; i < 4; i++) p[i] = (v >> (8 * i)) & 0xFF; }

static void send_frame(uint8_t type, const uint8_t *payload, uint8_t len) {
  uint8_t f[6 + 64 + 2];
  f[0] = 0xA5; f[1] = 0x5A; f[2] = len; f[3] = type; put16(f + 4, tx_seq++);
  memcpy(f + 6, payload, len);
  put16(f + 6 + len, crc16(f + 2, 4 + len));
  Serial.write(f, 8 + len);
}

static void send_sample() {
  uint8_t p[18];
  int16_t ma = (int16_t)(analogRead(PIN_ISENSE) * ISENSE_MA_PER_COUNT);
  uint16_t st = (enabled ? STATUS_ENABLED : 0) | (watchdog ? STATUS_WATCHDOG : 0);
  put32(p, micros()); put32(p + 4, (uint32_t)arm.read()); put32(p + 8, (uint32_t)pend.read());
  put16(p + 12, (uint16_t)ma); put16(p + 14, st); put16(p + 16, last_cmd_seq);
  send_frame(0x81, p, sizeof p);
}

static void drive(int16_t ma) {
  float duty = 255.0f * (float)(ma < 0 ? -ma : ma) / MAX_MA;
  digitalWrite(PIN_DIR, ma >= 0 ? HIGH : LOW);
  analogWrite(PIN_PWM, (int)(duty > 255.0f ? 255.0f : duty));
  digitalWrite(PIN_EN, enabled ? HIGH : LOW);
}

// receive: a small state machine that hunts for the sync bytes, checks the CRC and the sequence number
static uint8_t rx[6 + 64 + 2];
static size_t rx_n = 0;

static void on_frame(uint8_t type, uint16_t seq, const uint8_t *p, uint8_t len) {
  if (have_cmd && (uint16_t)(seq - last_cmd_seq) >= 0x8000) return;  // older than the last one: never applied
  if (type == 0x02) { arm.write(0); pend.write(0); send_sample(); return; }
  if (type != 0x01 || len != 4) return;
  have_cmd = true; last_cmd_seq = seq; t_last_cmd = millis(); watchdog = false;
  uint8_t mode = p[0];
  int16_t value = (int16_t)(p[1] | (p[2] << 8));
  enabled = (p[3] & 1) && mode == 1;
  cmd_ma = enabled ? value : 0;
#ifdef ONBOARD_CONTROLLER
  (void)value;
  if (!enabled) furuta_ctrl_reset(&ctrl);
#endif
}

static void receive() {
  while (Serial.available()) {
    uint8_t b = Serial.read();
    if (rx_n == 0 && b != 0xA5) continue;
    if (rx_n == 1 && b != 0x5A) { rx_n = (b == 0xA5); continue; }
    rx[rx_n++] = b;
    if (rx_n >= 3 && rx[2] > 64) { rx_n = 0; continue; }
    if (rx_n >= 6 && rx_n == (size_t)(8 + rx[2])) {
      uint8_t len = rx[2];
      uint16_t crc = rx[6 + len] | (rx[7 + len] << 8);
      if (crc == crc16(rx + 2, 4 + len)) on_frame(rx[3], rx[4] | (rx[5] << 8), rx + 6, len);
      rx_n = 0;
    }
  }
}

void setup() {
  pinMode(PIN_PWM, OUTPUT); pinMode(PIN_DIR, OUTPUT); pinMode(PIN_EN, OUTPUT);
  digitalWrite(PIN_EN, LOW);
  Serial.begin(1000000);
#ifdef ONBOARD_CONTROLLER
  furuta_ctrl_init(&ctrl);
#endif
  t_next = micros();
}

void loop() {
  receive();
  if ((int32_t)(micros() - t_next) < 0) return;
  t_next += PERIOD_US;
  if (millis() - t_last_cmd > WATCHDOG_MS) { watchdog = have_cmd; enabled = false; cmd_ma = 0; }
#ifdef ONBOARD_CONTROLLER
  if (enabled) {
    static uint32_t k = 0;
    furuta_ctrl_real y[2], u[1];
    y[0] = 6.2831853f * (float)arm.read() / COUNTS_PER_REV;
    y[1] = 3.1415927f + 6.2831853f * (float)pend.read() / COUNTS_PER_REV;  // phi = pi hanging at the zero
    furuta_ctrl_step(&ctrl, (furuta_ctrl_real)(k++ * FURUTA_CTRL_DT), y, u);
    cmd_ma = (int16_t)(1000.0f * (float)u[0] / K_T);
  }
#endif
  drive(cmd_ma);
  send_sample();
}
