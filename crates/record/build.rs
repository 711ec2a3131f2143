//! Compiles `proto/marta.proto` without `protoc`: protox parses it into a descriptor
//! set, which is both the schema written into every recording and the input of
//! prost's code generator. It also writes, per message, accessors of its float fields
//! by name, so that the reward's terms map to their fields by the names in
//! `marta_vocab::Term`'s table, not by hand.

use protox::prost_reflect::prost_types::{
    DescriptorProto, FileDescriptorSet, field_descriptor_proto::Label, field_descriptor_proto::Type,
};
use std::fmt::Write as _;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto/marta.proto");
    let fds = protox::compile(["marta.proto"], ["proto"])?;
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(
        out.join("marta_descriptor.bin"),
        prost::Message::encode_to_vec(&fds),
    )?;
    std::fs::write(out.join("marta_floats.rs"), float_accessors(&fds)?)?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}

/// `float` and `float_mut` for each message with single float fields.
fn float_accessors(fds: &FileDescriptorSet) -> Result<String, std::fmt::Error> {
    let mut code = String::new();
    for message in fds.file.iter().flat_map(|f| &f.message_type) {
        let fields = float_fields(message);
        if fields.is_empty() {
            continue;
        }
        let arm = |f: &str, take: &str| format!("            \"{f}\" => Some({take}self.{f}),\n");
        let get: String = fields.iter().map(|f| arm(f, "")).collect();
        let set: String = fields.iter().map(|f| arm(f, "&mut ")).collect();
        write!(
            code,
            "impl {name} {{
    /// Its float field `name`, if it has one.
    pub fn float(&self, name: &str) -> Option<f32> {{
        match name {{
{get}            _ => None,
        }}
    }}

    /// Its float field `name`, to set, if it has one.
    pub fn float_mut(&mut self, name: &str) -> Option<&mut f32> {{
        match name {{
{set}            _ => None,
        }}
    }}
}}

",
            name = message.name()
        )?;
    }
    Ok(code)
}

/// The names of a message's float fields that are not repeated.
fn float_fields(message: &DescriptorProto) -> Vec<&str> {
    message
        .field
        .iter()
        .filter(|f| f.r#type() == Type::Float && f.label() != Label::Repeated)
        .map(|f| f.name())
        .collect()
}
