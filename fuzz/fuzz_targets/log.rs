#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| fluentpick_tests::fuzz::log(data));
