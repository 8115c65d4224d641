//! `unrep certs`: the test credentials of a secured run (docs/security.md).
//! One certificate authority; a key and certificate for the router (its
//! names as subject alternative names, checked by every client) and for
//! each process (its node name as common name, the ACL subject); a random
//! password per process and the router's dictionary of them.

use anyhow::Context;
use rand::Rng;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, KeyPair,
    KeyUsagePurpose, SanType,
};
use std::path::Path;

fn san(name: &str) -> anyhow::Result<SanType> {
    Ok(match name.parse::<std::net::IpAddr>() {
        Ok(ip) => SanType::IpAddress(ip),
        Err(_) => SanType::DnsName(
            name.try_into()
                .with_context(|| format!("--san `{name}`: not a DNS name"))?,
        ),
    })
}

fn password() -> String {
    const ABC: &[u8] = b"ABCDEFGHJKLMNPQRSTUVWXYZabcdefghijkmnopqrstuvwxyz23456789";
    let mut r = rand::rngs::OsRng;
    (0..24)
        .map(|_| ABC[r.gen_range(0..ABC.len())] as char)
        .collect()
}

fn write(dir: &Path, name: &str, text: &str, secret: bool) -> anyhow::Result<()> {
    let p = dir.join(name);
    std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
    #[cfg(unix)]
    if secret {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600))?;
    }
    let _ = secret;
    Ok(())
}

/// Writes ca.pem/ca.key, router.pem/.key (names `router_names`), and for
/// each of `processes` NAME.pem/.key/.password, plus credentials.txt.
pub fn generate(dir: &Path, router_names: &[String], processes: &[String]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let ca_key = KeyPair::generate()?;
    let mut ca = CertificateParams::default();
    ca.distinguished_name
        .push(DnType::CommonName, "unrep run CA");
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::CrlSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    let ca_cert = ca.self_signed(&ca_key)?;
    write(dir, "ca.pem", &ca_cert.pem(), false)?;
    write(dir, "ca.key", &ca_key.serialize_pem(), true)?;
    let leaf = |cn: &str, sans: Vec<SanType>| -> anyhow::Result<(String, String)> {
        let key = KeyPair::generate()?;
        let mut p = CertificateParams::default();
        p.distinguished_name.push(DnType::CommonName, cn);
        p.subject_alt_names = sans;
        p.key_usages = vec![
            KeyUsagePurpose::DigitalSignature,
            KeyUsagePurpose::KeyEncipherment,
        ];
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        let c = p.signed_by(&key, &ca_cert, &ca_key)?;
        Ok((c.pem(), key.serialize_pem()))
    };
    let sans = router_names
        .iter()
        .map(|n| san(n))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (pem, key) = leaf("router", sans)?;
    write(dir, "router.pem", &pem, false)?;
    write(dir, "router.key", &key, true)?;
    let mut dictionary = String::new();
    for n in processes {
        let (pem, key) = leaf(n, vec![san(n)?])?;
        write(dir, &format!("{n}.pem"), &pem, false)?;
        write(dir, &format!("{n}.key"), &key, true)?;
        let pw = password();
        write(dir, &format!("{n}.password"), &pw, true)?;
        dictionary += &format!("{n}:{pw}\n");
    }
    write(dir, "credentials.txt", &dictionary, true)?;
    Ok(())
}
