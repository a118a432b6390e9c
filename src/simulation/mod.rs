pub mod time_domain;
