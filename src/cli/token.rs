//! `wetclutch token new NAME --scopes …`: a fresh API token and its line for the tokens file
//! (see [`crate::api::auth::tokens`]). The token goes to whoever will use it; only the line,
//! which holds its SHA-256, goes into the file the server reads.

use super::CliError;
use crate::api::auth::tokens::{check_name, file_line, fresh_token, Scopes};
use crate::schema::FieldError;

/// Arguments of `wetclutch token`.
#[derive(Debug, Clone, clap::Args)]
pub struct TokenArgs {
    #[command(subcommand)]
    pub command: TokenCommand,
}

#[derive(Debug, Clone, clap::Subcommand)]
pub enum TokenCommand {
    /// Print a fresh random token on the first line and its line for --api-tokens-file on the second.
    New {
        /// The token's name, which jobs and designs it submits record as `submitted_by`
        /// (1 to 64 letters, digits, '.', '_' or '-').
        name: String,
        /// Comma-separated scopes: read (GET), submit (POST, and cancelling or deleting what
        /// it submitted), admin (everything, on anyone's jobs and designs).
        #[arg(long)]
        scopes: String,
    },
}

/// The two lines `wetclutch token new` prints.
pub fn run_token(args: &TokenArgs) -> Result<String, CliError> {
    let TokenCommand::New { name, scopes } = &args.command;
    let mut errors = Vec::new();
    if let Err(why) = check_name(name) {
        errors.push(FieldError::new("NAME", why));
    }
    let scopes =
        Scopes::parse_list(scopes).map_err(|why| errors.push(FieldError::new("--scopes", why)));
    let scopes = match scopes {
        Ok(scopes) if errors.is_empty() => scopes,
        _ => {
            return Err(CliError::Invalid {
                source_name: "token".into(),
                errors,
            })
        }
    };
    let token = fresh_token().map_err(|e| CliError::Random(e.to_string()))?;
    Ok(format!("{token}\n{}\n", file_line(name, scopes, &token)))
}
