#!/usr/bin/env bash
# Generates DDS Security credentials (OMG DDS Security 1.1 builtin plugins, as in Cyclone DDS) for
# the hapnet participants master, slave and analyzer: an identity CA, a permissions CA, one
# identity certificate and one signed permissions document per participant, and a signed
# governance document.
# Usage: deploy/security/make-credentials.sh --out DIR [--prefix hapnet_] [--domains 0-230]
#          [--days 3650] [--cn-suffix STRING] [--force]
# Exit status: 0 done, 1 refused or failed, 2 bad arguments.
set -euo pipefail

usage() {
  cat <<'TXT'
Usage: make-credentials.sh --out DIR [options]
  --out DIR          write the credentials into DIR (created if missing)
  --prefix STRING    topic name prefix, [A-Za-z0-9_]* (default hapnet_)
  --domains RANGE    DDS domain ids covered, "A-B" or "N", 0..232 (default 0-230)
  --days N           validity of certificates and permissions in days, 1..36500 (default 3650)
  --cn-suffix STRING appended to each identity's common name, e.g. " lab2"
                     ([A-Za-z0-9 _.-]*, not ending in a space)
  --force            overwrite credentials already in DIR
  -h, --help         this text
TXT
}

die_usage() {
  echo "make-credentials.sh: $*" >&2
  echo "Try 'make-credentials.sh --help'." >&2
  exit 2
}

die() {
  echo "make-credentials.sh: error: $*" >&2
  exit 1
}

out=""
prefix="hapnet_"
domains="0-230"
days="3650"
cn_suffix=""
force=0

while (($# > 0)); do
  case "$1" in
    --out | --prefix | --domains | --days | --cn-suffix)
      (($# >= 2)) || die_usage "option $1 needs a value"
      case "$1" in
        --out) out="$2" ;;
        --prefix) prefix="$2" ;;
        --domains) domains="$2" ;;
        --days) days="$2" ;;
        --cn-suffix) cn_suffix="$2" ;;
      esac
      shift 2
      ;;
    --force) force=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) die_usage "unknown option or argument '$1'" ;;
  esac
done

[[ -n "$out" ]] || die_usage "--out DIR is required"
# Topic names go into the permissions unescaped and are matched there as fnmatch patterns, so
# only characters that are neither XML nor wildcard syntax are accepted.
[[ "$prefix" =~ ^[A-Za-z0-9_]*$ ]] || die_usage "--prefix '$prefix' may contain only letters, digits and '_'"
# The subject must survive the DN -> RFC 2253 -> XML round trip unchanged: no characters that
# RFC 2253 or XML would escape, and no trailing space (RFC 2253 escapes it).
[[ "$cn_suffix" =~ ^[A-Za-z0-9\ _.-]*$ && "$cn_suffix" != *" " ]] ||
  die_usage "--cn-suffix '$cn_suffix' may contain only letters, digits, ' ', '_', '.', '-' and must not end in a space"
# Cyclone parses validity dates only up to the year 2262: 100 years is the most that stays valid.
if ! [[ "$days" =~ ^[1-9][0-9]{0,4}$ ]] || [ "$days" -gt 36500 ]; then
  die_usage "--days '$days' must be a whole number of days, 1..36500"
fi

# Domain ids above 232 have no RTPS port mapping with the default port parameters.
max_domain=232
if [[ "$domains" =~ ^([0-9]{1,3})-([0-9]{1,3})$ ]]; then
  dom_min=$((10#${BASH_REMATCH[1]}))
  dom_max=$((10#${BASH_REMATCH[2]}))
elif [[ "$domains" =~ ^([0-9]{1,3})$ ]]; then
  dom_min=$((10#${BASH_REMATCH[1]}))
  dom_max=$dom_min
else
  die_usage "--domains '$domains' must be 'A-B' or 'N'"
fi
((dom_min <= dom_max)) || die_usage "--domains '$domains': the first id is above the last"
((dom_max <= max_domain)) || die_usage "--domains '$domains': domain ids go up to $max_domain"

command -v openssl >/dev/null || die "openssl not found"

participants=(master slave analyzer)
outputs=(identity_ca.key identity_ca.pem permissions_ca.key permissions_ca.pem
  governance.xml governance.p7s)
for p in "${participants[@]}"; do
  outputs+=("$p.key" "$p.pem" "$p-permissions.xml" "$p-permissions.p7s")
done

if [[ -e "$out" && ! -d "$out" ]]; then
  die "'$out' exists and is not a directory"
fi
mkdir -p "$out"
if ((!force)); then
  for f in "${outputs[@]}"; do
    if [[ -e "$out/$f" ]]; then
      die "'$out' already holds credentials ($f); use --force to replace them"
    fi
  done
fi

# Everything is made in a scratch folder inside DIR (so the final mv is a rename on the same
# file system) and moved into place only once all of it verifies: a failed run leaves any
# previous credentials intact. umask 077 keeps private keys unreadable from their creation on.
umask 077
work="$(mktemp -d "$out/.make-credentials.XXXXXX")"
trap 'rm -rf -- "$work"' EXIT

# Own minimal openssl configuration, so the extensions do not depend on the system's openssl.cnf.
cat >"$work/openssl.cnf" <<'CNF'
[ req ]
distinguished_name = req_dn
prompt = no
[ req_dn ]
[ ca_identity ]
basicConstraints = critical, CA:TRUE
keyUsage = critical, keyCertSign, cRLSign
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid:always
# S/MIME verification of documents signed directly by this CA checks the signer's keyUsage
# for digitalSignature ("unsuitable certificate purpose" without it).
[ ca_permissions ]
basicConstraints = critical, CA:TRUE
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid:always
[ identity ]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid, issuer
CNF

ssl() {
  local log="$work/openssl.log"
  if ! OPENSSL_CONF="$work/openssl.cnf" openssl "$@" >"$log" 2>&1; then
    cat "$log" >&2
    die "openssl $1 failed"
  fi
}

new_key() {
  ssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1"
}

serial() {
  # 16 random bytes, top bit cleared so the serial is positive whatever the first byte.
  local hex
  hex="$(openssl rand -hex 16)"
  printf '0x%x%s' $((0x${hex:0:2} & 0x7f)) "${hex:2}"
}

make_ca() {
  local name="$1" cn="$2" ext="$3"
  new_key "$work/$name.key"
  ssl req -new -x509 -config "$work/openssl.cnf" -extensions "$ext" -key "$work/$name.key" \
    -subj "/O=hapnet/CN=$cn" -days "$days" -sha256 -set_serial "$(serial)" -out "$work/$name.pem"
}

make_identity() {
  local name="$1"
  new_key "$work/$name.key"
  ssl req -new -config "$work/openssl.cnf" -key "$work/$name.key" \
    -subj "/O=hapnet/CN=hapnet $name$cn_suffix" -out "$work/$name.csr"
  ssl x509 -req -in "$work/$name.csr" -CA "$work/identity_ca.pem" -CAkey "$work/identity_ca.key" \
    -set_serial "$(serial)" -days "$days" -sha256 -extfile "$work/openssl.cnf" \
    -extensions identity -out "$work/$name.pem"
  rm -f -- "$work/$name.csr"
}

sign() {
  ssl smime -sign -text -in "$work/$1.xml" -out "$work/$1.p7s" \
    -signer "$work/permissions_ca.pem" -inkey "$work/permissions_ca.key"
}

if ((dom_min == dom_max)); then
  domains_xml="<id>$dom_min</id>"
else
  domains_xml="<id_range><min>$dom_min</min><max>$dom_max</max></id_range>"
fi

write_governance() {
  # rtps_protection_kind SIGN (works with Cyclone 0.10.2): submessage and payload protection
  # leave the RTPS header and INFO_TS / INFO_DST unprotected, and the nodes order samples by
  # source timestamp, so a forged timestamp could make readers drop genuine samples. SIGN puts
  # one HMAC over each whole message; ENCRYPT would only add secrecy for those headers. Over
  # loopback, SIGN cost no more than NONE within the measurement noise.
  cat >"$work/governance.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        $domains_xml
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
}

# Prints a <publish> or <subscribe> element for the given topic suffixes.
criteria() {
  local kind="$1" t
  shift
  printf '        <%s>\n          <topics>\n' "$kind"
  for t in "$@"; do
    printf '            <topic>%s%s</topic>\n' "$prefix" "$t"
  done
  # hapnet uses the default partition only; spelled out so the grant says so.
  printf '          </topics>\n          <partitions>\n            <partition></partition>\n          </partitions>\n        </%s>\n' "$kind"
}

write_permissions() {
  local name="$1" subject not_before not_after rules
  subject="$(openssl x509 -noout -subject -nameopt RFC2253 -in "$work/$name.pem")"
  subject="${subject#subject=}"
  # A day early, so that a host whose clock is behind this machine's accepts the permissions.
  not_before="$(date -u -d "-1 day" +%Y-%m-%dT%H:%M:%SZ)"
  not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%SZ)"
  # Each node writes its control topics (state, probe) and its telemetry and reads the peer's
  # control topics. The analyzer reads only the two telemetry topics and writes the modes: it
  # may neither write nor read a control topic.
  case "$name" in
    master)
      rules="$(criteria publish master_state master_probe master_telemetry
        criteria subscribe slave_state slave_probe)" ;;
    slave)
      rules="$(criteria publish slave_state slave_probe slave_telemetry
        criteria subscribe master_state master_probe)" ;;
    analyzer)
      rules="$(criteria publish modes; criteria subscribe master_telemetry slave_telemetry)" ;;
  esac
  cat >"$work/$name-permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="hapnet_${name}">
      <subject_name>$subject</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains>
          $domains_xml
        </domains>
$rules
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
}

make_ca identity_ca "hapnet identity CA" ca_identity
make_ca permissions_ca "hapnet permissions CA" ca_permissions
write_governance
sign governance
for p in "${participants[@]}"; do
  make_identity "$p"
  write_permissions "$p"
  sign "$p-permissions"
done

# Check with openssl what Cyclone will check at participant creation, and that each signed
# document carries exactly its XML source.
for doc in governance "${participants[@]/%/-permissions}"; do
  if ! openssl smime -verify -text -in "$work/$doc.p7s" -CAfile "$work/permissions_ca.pem" \
    -out "$work/$doc.verified" 2>"$work/openssl.log"; then
    cat "$work/openssl.log" >&2
    die "$doc.p7s does not verify against permissions_ca.pem"
  fi
  cmp -s <(tr -d '\r' <"$work/$doc.verified") "$work/$doc.xml" ||
    die "$doc.p7s does not hold the content of $doc.xml"
  rm -f -- "$work/$doc.verified"
done
for p in "${participants[@]}"; do
  openssl verify -CAfile "$work/identity_ca.pem" "$work/$p.pem" >/dev/null 2>"$work/openssl.log" || {
    cat "$work/openssl.log" >&2
    die "$p.pem does not verify against identity_ca.pem"
  }
  # A key from an earlier run left beside a new certificate would only fail at the handshake.
  [[ "$(openssl pkey -in "$work/$p.key" -pubout)" == "$(openssl x509 -in "$work/$p.pem" -noout -pubkey)" ]] ||
    die "$p.key does not match $p.pem"
done

for f in "${outputs[@]}"; do
  case "$f" in
    *.key) chmod 600 "$work/$f" ;;
    *) chmod 644 "$work/$f" ;;
  esac
  mv -f -- "$work/$f" "$out/$f"
done

echo "DDS Security credentials in $out (domains $domains, topic prefix '$prefix', valid $days days):"
echo "  CAs:        identity_ca.pem, permissions_ca.pem (keys identity_ca.key, permissions_ca.key)"
echo "  governance: governance.p7s (source governance.xml)"
for p in "${participants[@]}"; do
  subject="$(openssl x509 -noout -subject -nameopt RFC2253 -in "$out/$p.pem")"
  printf '  %-11s %s.pem, %s.key, %s-permissions.p7s  subject "%s"\n' "$p:" "$p" "$p" "$p" "${subject#subject=}"
done
echo "Verified: signed documents against permissions_ca.pem, certificates against identity_ca.pem."
echo "Private keys (*.key) are mode 600; a node needs only its own key, no CA key."
