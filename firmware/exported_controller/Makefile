# Build exported_controller.ino with a `furutalab export` for an Arduino Uno (ATmega328P, 16 MHz) with avr-gcc and
# Debian's Arduino AVR core, as the Arduino IDE would, but with the sketch and the export's C warning-free under
# -Wall -Wextra -Werror (docs/codegen.md, "On an Arduino"):
#   furutalab export --controller ofsmc --rig paper-rig --precision float32 --out gen
#   make -C firmware/exported_controller GEN=$PWD/gen BUILD=/tmp/uno   -> /tmp/uno/exported_controller.elf, .hex
#   make -C firmware/exported_controller GEN=$PWD/gen BUILD=/tmp/uno selftest   (an export with --vectors <= 100)
#        -> /tmp/uno/selftest.elf: simavr -m atmega328p -f 16000000 /tmp/uno/selftest.elf prints the verdict
# Only a float32 export without the disturbance observer fits an AVR (double is 32-bit there: the export refuses
# to compile otherwise). Debian packages: gcc-avr avr-libc arduino-core-avr.
GEN ?= .
BUILD ?= build
PREFIX ?= furuta_ctrl
CORE ?= /usr/share/arduino/hardware/arduino/avr
MCU = atmega328p
DEFS = -mmcu=$(MCU) -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR
INC = -I$(CORE)/cores/arduino -I$(CORE)/variants/standard -I$(GEN)
COMMON = -Os -g -ffunction-sections -fdata-sections $(DEFS) $(INC)
STRICT = -Wall -Wextra -Werror
CORE_C = $(wildcard $(CORE)/cores/arduino/*.c)
CORE_CPP = $(wildcard $(CORE)/cores/arduino/*.cpp)
CORE_S = $(wildcard $(CORE)/cores/arduino/*.S)
CORE_OBJ = $(patsubst $(CORE)/cores/arduino/%,$(BUILD)/core/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))

all: $(BUILD)/exported_controller.hex

$(BUILD)/exported_controller.cpp: exported_controller.ino
	@mkdir -p $(BUILD)
	printf '#include <Arduino.h>\n#line 1 "exported_controller.ino"\n' > $@ && cat $< >> $@

$(BUILD)/exported_controller.o: $(BUILD)/exported_controller.cpp $(GEN)/$(PREFIX).h
	avr-g++ -c $(COMMON) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics $(STRICT) -o $@ $<

# the export as the IDE compiles a sketch's .c files (-std=gnu11), with strict warnings as errors
$(BUILD)/$(PREFIX).o: $(GEN)/$(PREFIX).c $(GEN)/$(PREFIX).h
	@mkdir -p $(BUILD)
	avr-gcc -c $(COMMON) -std=gnu11 $(STRICT) -o $@ $<

# the Arduino core as its makers build it (-w); DECIMAL_DIG: Debian's avr-gcc <float.h> defines it for C only
$(BUILD)/core/%.c.o: $(CORE)/cores/arduino/%.c
	@mkdir -p $(BUILD)/core
	avr-gcc -c $(COMMON) -std=gnu11 -w -o $@ $<

$(BUILD)/core/%.cpp.o: $(CORE)/cores/arduino/%.cpp
	@mkdir -p $(BUILD)/core
	avr-g++ -c $(COMMON) -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics -w \
	  -DDECIMAL_DIG=__DECIMAL_DIG__ -o $@ $<

$(BUILD)/core/%.S.o: $(CORE)/cores/arduino/%.S
	@mkdir -p $(BUILD)/core
	avr-gcc -c $(COMMON) -x assembler-with-cpp -o $@ $<

$(BUILD)/exported_controller.elf: $(BUILD)/exported_controller.o $(BUILD)/$(PREFIX).o $(CORE_OBJ)
	avr-gcc -Os -Wl,--gc-sections -mmcu=$(MCU) -o $@ $^ -lm
	avr-size $@

$(BUILD)/exported_controller.hex: $(BUILD)/exported_controller.elf
	avr-objcopy -O ihex -R .eeprom $< $@

selftest: $(BUILD)/selftest.elf

$(BUILD)/selftest.elf: avr_selftest.c $(BUILD)/$(PREFIX).o $(GEN)/$(PREFIX)_test.c
	avr-gcc $(COMMON) -std=gnu11 $(STRICT) -Wl,--gc-sections -o $@ avr_selftest.c $(GEN)/$(PREFIX)_test.c \
	  $(BUILD)/$(PREFIX).o -lm
	avr-size $@

clean:
	rm -rf $(BUILD)

.PHONY: all clean selftest
