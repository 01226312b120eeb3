# Build furuta_rig.ino for an Arduino Uno (ATmega328P, 16 MHz) with avr-gcc and Debian's Arduino AVR core, and the
# simavr bridge that runs it with its UART on a pseudo-terminal (docs/hardware.md, "The firmware, run").
#   make BUILD=/tmp/fw            -> $(BUILD)/furuta_rig.elf, $(BUILD)/furuta_rig_sim
# Debian packages: gcc-avr avr-libc arduino-core-avr (the firmware), libsimavr-dev (the bridge).
BUILD ?= build
CORE ?= /usr/share/arduino/hardware/arduino/avr
MCU = atmega328p
DEFS = -mmcu=$(MCU) -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR
INC = -I$(CORE)/cores/arduino -I$(CORE)/variants/standard
COMMON = -Os -g -ffunction-sections -fdata-sections $(DEFS) $(INC)
CORE_C = $(wildcard $(CORE)/cores/arduino/*.c)
CORE_CPP = $(wildcard $(CORE)/cores/arduino/*.cpp)
CORE_S = $(wildcard $(CORE)/cores/arduino/*.S)
CORE_OBJ = $(patsubst $(CORE)/cores/arduino/%,$(BUILD)/core/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))

all: $(BUILD)/furuta_rig.elf $(BUILD)/furuta_rig_sim

# the sketch itself with strict warnings as errors; the Arduino core as its makers build it (-w)
$(BUILD)/furuta_rig.cpp: furuta_rig.ino
	@mkdir -p $(BUILD)
	printf '#include <Arduino.h>\n#line 1 "furuta_rig.ino"\n' > $@ && cat $< >> $@

$(BUILD)/furuta_rig.o: $(BUILD)/furuta_rig.cpp
	avr-g++ -c $(COMMON) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -Wall -Wextra -Werror -o $@ $<

$(BUILD)/core/%.c.o: $(CORE)/cores/arduino/%.c
	@mkdir -p $(BUILD)/core
	avr-gcc -c $(COMMON) -std=gnu11 -w -o $@ $<

# DECIMAL_DIG: the core's WString.cpp uses it in C++, where Debian's avr-gcc 5.4 <float.h> defines it for C only
$(BUILD)/core/%.cpp.o: $(CORE)/cores/arduino/%.cpp
	@mkdir -p $(BUILD)/core
	avr-g++ -c $(COMMON) -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics -w \
	  -DDECIMAL_DIG=__DECIMAL_DIG__ -o $@ $<

$(BUILD)/core/%.S.o: $(CORE)/cores/arduino/%.S
	@mkdir -p $(BUILD)/core
	avr-gcc -c $(COMMON) -x assembler-with-cpp -o $@ $<

$(BUILD)/furuta_rig.elf: $(BUILD)/furuta_rig.o $(CORE_OBJ)
	avr-gcc -Os -Wl,--gc-sections -mmcu=$(MCU) -o $@ $^ -lm
	avr-size $@

$(BUILD)/furuta_rig_sim: simavr/furuta_rig_sim.c
	@mkdir -p $(BUILD)
	cc -O2 -Wall -Wextra -Werror -I/usr/include/simavr -I/usr/include/simavr/parts -o $@ $< -lsimavrparts -lsimavr -lpthread -lutil

clean:
	rm -rf $(BUILD)

.PHONY: all clean
