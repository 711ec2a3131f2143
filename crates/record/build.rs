//! Compiles `proto/marta.proto` without `protoc`: protox parses it into a descriptor
//! set, which is both the schema written into every recording and the input of
//! prost's code generator.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto/marta.proto");
    let fds = protox::compile(["marta.proto"], ["proto"])?;
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(
        out.join("marta_descriptor.bin"),
        prost::Message::encode_to_vec(&fds),
    )?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}
