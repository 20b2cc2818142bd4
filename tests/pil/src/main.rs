//! The PIL firmware (see the crate docs and [`pil::harness`]).
//!
//! On `thumbv7em-none-eabihf` (QEMU `mps2-an386` or `mps2-an500` with semihosting) it reads
//! `pil-input.bin` and writes `pil-output.bin` in QEMU's working directory, prints the
//! number of samples and exits with status 0, or prints the error and exits with status 1.
//! On the host it is `pil INPUT OUTPUT`, the same loop over files.

#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod firmware {
    use cortex_m_semihosting::{debug, hprintln, nr, syscall};
    use pil::harness::{self, Error, Sink, Source};

    /// A host file opened through semihosting (`SYS_OPEN`, `SYS_READ`, `SYS_WRITE`).
    struct HostFile(usize);

    impl HostFile {
        /// `name` ends with a NUL byte; `mode` is a semihosting open mode.
        fn open(name: &[u8], mode: usize) -> Option<Self> {
            // SAFETY: SYS_OPEN reads `len` bytes of the NUL-terminated name, which lives
            // for the call
            let fd = unsafe { syscall!(OPEN, name.as_ptr(), mode, name.len() - 1) };
            (fd as isize != -1).then_some(Self(fd))
        }
    }

    impl Source for HostFile {
        fn read(&mut self, buf: &mut [u8]) -> Result<usize, Error> {
            let mut done = 0;
            while done < buf.len() {
                let rest = &mut buf[done..];
                // SAFETY: SYS_READ writes at most `rest.len()` bytes into `rest`; it returns
                // the number of bytes *not* read
                let missing = unsafe { syscall!(READ, self.0, rest.as_mut_ptr(), rest.len()) };
                if missing > rest.len() {
                    return Err(Error::Read);
                }
                if missing == rest.len() {
                    break; // end of file
                }
                done += rest.len() - missing;
            }
            Ok(done)
        }
    }

    impl Sink for HostFile {
        fn write_all(&mut self, buf: &[u8]) -> Result<(), Error> {
            // SAFETY: SYS_WRITE reads `buf.len()` bytes of `buf`; it returns the number of
            // bytes *not* written
            match unsafe { syscall!(WRITE, self.0, buf.as_ptr(), buf.len()) } {
                0 => Ok(()),
                _ => Err(Error::Write),
            }
        }
    }

    fn run() -> Result<u32, &'static str> {
        let mut input = HostFile::open(b"pil-input.bin\0", nr::open::R_BINARY)
            .ok_or("cannot open pil-input.bin")?;
        let mut output = HostFile::open(b"pil-output.bin\0", nr::open::W_TRUNC_BINARY)
            .ok_or("cannot create pil-output.bin")?;
        harness::run(&mut input, &mut output).map_err(|e| match e {
            Error::Read => "reading pil-input.bin failed",
            Error::Write => "writing pil-output.bin failed",
            Error::Header => "pil-input.bin has no complete GESOPIL1 header",
            Error::Truncated { .. } => "pil-input.bin ends inside a sample",
            Error::StepMismatch { .. } => "the one-function step differs from correct + predict",
        })
    }

    #[cortex_m_rt::entry]
    fn main() -> ! {
        match run() {
            Ok(samples) => {
                hprintln!("pil: {} samples", samples);
                debug::exit(debug::EXIT_SUCCESS);
            }
            Err(e) => {
                hprintln!("pil: {}", e);
                debug::exit(debug::EXIT_FAILURE);
            }
        }
        // unreachable under QEMU, which has exited
        loop {
            core::hint::spin_loop();
        }
    }

    #[panic_handler]
    fn panic(info: &core::panic::PanicInfo) -> ! {
        hprintln!("pil: panic: {}", info);
        debug::exit(debug::EXIT_FAILURE);
        // unreachable under QEMU, which has exited
        loop {
            core::hint::spin_loop();
        }
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    use pil::harness::{Error, Sink, Source};
    use std::io::{Read, Write};

    struct File(std::fs::File);
    impl Source for File {
        fn read(&mut self, buf: &mut [u8]) -> Result<usize, Error> {
            let mut done = 0;
            while done < buf.len() {
                match self.0.read(&mut buf[done..]) {
                    Ok(0) => break,
                    Ok(n) => done += n,
                    Err(_) => return Err(Error::Read),
                }
            }
            Ok(done)
        }
    }
    impl Sink for File {
        fn write_all(&mut self, buf: &[u8]) -> Result<(), Error> {
            self.0.write_all(buf).map_err(|_| Error::Write)
        }
    }

    let args: Vec<String> = std::env::args().collect();
    let [_, input, output] = &args[..] else {
        eprintln!(
            "usage: pil INPUT OUTPUT (the firmware build reads pil-input.bin over semihosting)"
        );
        std::process::exit(2);
    };
    if std::fs::symlink_metadata(output).is_ok_and(|m| !m.file_type().is_file()) {
        eprintln!("pil: {output} exists and is not a regular file; it is left alone");
        std::process::exit(2);
    }
    let result = std::fs::File::open(input)
        .map_err(|e| format!("{input}: {e}"))
        .and_then(|i| {
            let o = std::fs::File::create(output).map_err(|e| format!("{output}: {e}"))?;
            pil::harness::run(&mut File(i), &mut File(o)).map_err(|e| e.to_string())
        });
    match result {
        Ok(n) => println!("pil: {n} samples"),
        Err(e) => {
            eprintln!("pil: {e}");
            std::process::exit(1);
        }
    }
}
