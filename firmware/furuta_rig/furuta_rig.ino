// furuta_rig.ino - firmware of furutalab's open-hardware serial rig: an Arduino Uno (ATmega328P, 16 MHz) or a
// Teensy 4.x, two quadrature encoders and a motor driver. It speaks the protocol of furutalab/hw/protocol.py
// (docs/hardware.md): every 1 ms it samples both encoders and sends a SAMPLE frame; inside a session it applies
// the newest valid COMMAND frame; with no valid command for WATCHDOG_MS it disables the amplifier.
//
// Frame: A5 5A | len | type | seq (u16) | payload | crc16 (CCITT-FALSE over len..payload), little-endian.
//   SAMPLE  (0x81): u32 t_us, i32 arm counts, i32 pendulum counts, i16 current mA, u16 status, u16 last seq,
//                   u16 session
//   COMMAND (0x01): u8 mode (0 off, 1 current mA, 2 voltage mV, 3 duty/32767), i16 value, u8 flags (bit0 enable)
//   ZERO    (0x02): zero both encoders (the pendulum hanging at rest), answer with a SAMPLE
//   HELLO   (0x03): u16 session id: start a session (see on_frame), answer with a SAMPLE
//
// Sessions: after power-up no frame but HELLO is applied. A HELLO with a new session id disables the amplifier
// and makes its sequence number the last one applied, whatever it is (so a host may number from 0 again on a
// board that stayed powered); a HELLO with the running session's id is a duplicate and is ignored. Every other
// frame is applied only if its sequence number is newer than the last one applied: a duplicate or an older frame
// never is.
//
// Wiring (change the pins below). On an Uno only pins 2 and 3 have interrupts, so each encoder has its A channel
// on one of them: arm encoder A/B on 2/4, pendulum encoder A/B on 3/5. (On a Teensy every pin has interrupts.)
// Driver: PWM on 9 (the set point: current, voltage or duty, by the command's mode), direction on 8, enable on 7
// (active high); its current-sense output on A0.

#if defined(__has_include)
#if __has_include(<Encoder.h>)
#include <Encoder.h>  // PJRC's quadrature encoder library: 4x decoding, interrupts on the A pins
#define HAVE_PJRC_ENCODER 1
#endif
#endif

#ifndef HAVE_PJRC_ENCODER
// Without PJRC's library: 2x decoding on the A channel's interrupt (each edge of A, direction from B), so the
// counts per revolution are half of the 4x figure; give the host --counts accordingly.
class Encoder {
 public:
  Encoder(uint8_t a, uint8_t b) : pa(a), pb(b), count(0) {}
  void begin(void (*isr)()) {
    pinMode(pa, INPUT_PULLUP); pinMode(pb, INPUT_PULLUP);
    attachInterrupt(digitalPinToInterrupt(pa), isr, CHANGE);
  }
  void edge() { count += (digitalRead(pa) == digitalRead(pb)) ? -1 : 1; }
  int32_t read() { noInterrupts(); int32_t c = count; interrupts(); return c; }
  void write(int32_t c) { noInterrupts(); count = c; interrupts(); }
 private:
  uint8_t pa, pb;
  volatile int32_t count;
};
#endif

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

static const int PIN_ARM_A = 2, PIN_ARM_B = 4, PIN_PEN_A = 3, PIN_PEN_B = 5;
static const int PIN_PWM = 9, PIN_DIR = 8, PIN_EN = 7, PIN_ISENSE = A0;
static const float MAX_MA = 8000.0f;           // the driver's full-scale current set point [mA] (mode 1)
static const float SUPPLY_MV = 48000.0f;       // the bridge's supply [mV] (mode 2: duty = voltage / supply)
static const float ISENSE_MA_PER_COUNT = 8.0f; // current-sense calibration
static const uint32_t PERIOD_US = 1000, WATCHDOG_MS = 50;
enum { STATUS_ENABLED = 1, STATUS_WATCHDOG = 2, STATUS_FAULT = 4, STATUS_ESTOP = 8, STATUS_STALE_CMD = 16 };
enum { MODE_OFF = 0, MODE_CURRENT = 1, MODE_VOLTAGE = 2, MODE_DUTY = 3 };
enum { T_COMMAND = 0x01, T_ZERO = 0x02, T_HELLO = 0x03, T_SAMPLE = 0x81 };

static Encoder arm(PIN_ARM_A, PIN_ARM_B), pend(PIN_PEN_A, PIN_PEN_B);
static uint16_t tx_seq = 0, last_seq = 0, session = 0;  // session 0: none (after power-up)
static bool enabled = false, watchdog = false;
static float duty = 0.0f;  // signed, -1..1
static uint32_t t_last_cmd = 0, t_next = 0;

static uint16_t crc16(const uint8_t *d, size_t n) {  // CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF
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
  uint8_t p[20];
  int16_t ma = (int16_t)(analogRead(PIN_ISENSE) * ISENSE_MA_PER_COUNT);
  uint16_t st = (enabled ? STATUS_ENABLED : 0) | (watchdog ? STATUS_WATCHDOG : 0);
  put32(p, micros()); put32(p + 4, (uint32_t)arm.read()); put32(p + 8, (uint32_t)pend.read());
  put16(p + 12, (uint16_t)ma); put16(p + 14, st); put16(p + 16, last_seq); put16(p + 18, session);
  send_frame(T_SAMPLE, p, sizeof p);
}

static void drive() {
  float d = enabled ? duty : 0.0f;
  float m = d < 0 ? -d : d;
  digitalWrite(PIN_DIR, d >= 0 ? HIGH : LOW);
  analogWrite(PIN_PWM, (int)(255.0f * (m > 1.0f ? 1.0f : m)));
  digitalWrite(PIN_EN, enabled ? HIGH : LOW);
}

static void disable_output() { enabled = false; duty = 0.0f; drive(); }

static void on_command(const uint8_t *p) {
  uint8_t mode = p[0];
  int16_t value = (int16_t)(p[1] | (p[2] << 8));
  enabled = (p[3] & 1) && mode != MODE_OFF && mode <= MODE_DUTY;
  if (mode == MODE_CURRENT) duty = (float)value / MAX_MA;
  else if (mode == MODE_VOLTAGE) duty = (float)value / SUPPLY_MV;
  else if (mode == MODE_DUTY) duty = (float)value / 32767.0f;
  else duty = 0.0f;
#ifdef ONBOARD_CONTROLLER
  if (!enabled) furuta_ctrl_reset(&ctrl);
#endif
}

static void on_frame(uint8_t type, uint16_t seq, const uint8_t *p, uint8_t len) {
  if (type == T_HELLO && len == 2) {
    uint16_t id = p[0] | (p[1] << 8);
    if (id == 0 || id == session) return;  // a duplicate of the running session's HELLO
    session = id; last_seq = seq; watchdog = false; t_last_cmd = millis();
    disable_output();
    send_sample();
    return;
  }
  if (session == 0) return;                                        // no session: nothing is applied
  uint16_t ahead = (uint16_t)(seq - last_seq);
  if (ahead == 0 || ahead >= 0x8000) return;                       // not newer: never applied
  if (type == T_ZERO) { last_seq = seq; arm.write(0); pend.write(0); send_sample(); return; }
  if (type != T_COMMAND || len != 4) return;
  last_seq = seq; t_last_cmd = millis(); watchdog = false;
  on_command(p);
}

// receive: a small state machine that hunts for the sync bytes and checks the length and the CRC
static uint8_t rx[6 + 64 + 2];
static size_t rx_n = 0;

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

#ifndef HAVE_PJRC_ENCODER
static void arm_edge() { arm.edge(); }
static void pend_edge() { pend.edge(); }
#endif

void setup() {
  pinMode(PIN_PWM, OUTPUT); pinMode(PIN_DIR, OUTPUT); pinMode(PIN_EN, OUTPUT);
  digitalWrite(PIN_EN, LOW);
#ifndef HAVE_PJRC_ENCODER
  arm.begin(arm_edge); pend.begin(pend_edge);
#endif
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
  if (session != 0 && millis() - t_last_cmd > WATCHDOG_MS) {  // the host went silent: output off
    if (enabled || !watchdog) disable_output();
    watchdog = true;
  }
#ifdef ONBOARD_CONTROLLER
  if (enabled) {
    static uint32_t k = 0;
    furuta_ctrl_real y[2], u[1];
    y[0] = 6.2831853f * (float)arm.read() / COUNTS_PER_REV;
    y[1] = 3.1415927f + 6.2831853f * (float)pend.read() / COUNTS_PER_REV;  // phi = pi hanging at the zero
    furuta_ctrl_step(&ctrl, (furuta_ctrl_real)(k++ * FURUTA_CTRL_DT), y, u);
    duty = (float)u[0] / K_T * 1000.0f / MAX_MA;
  }
#endif
  drive();
  send_sample();
}
