//! The choice flags of the libraries as `clap::ValueEnum`s. The libraries
//! cannot depend on clap, so each flag has a CLI-side type that converts into
//! the library's enum; its spellings are the library's own `name()`s where it
//! has them, so the command line and the library cannot drift apart.

#[cfg(any(feature = "filter", feature = "cluster"))]
use clap::ValueEnum;
#[cfg(any(feature = "filter", feature = "cluster"))]
use clap::builder::PossibleValue;

#[cfg(feature = "filter")]
pub use filter::{ClassifierArg, ClassifierItem, GridArg, classifiers_of};

#[cfg(feature = "filter")]
mod filter {
    use super::*;
    use terrain_filter::model::{ClassifierKind, Grid};

    /// `--classifier KIND`: one classifier kind (svm, mlp, knn, pnn, gmm,
    /// forest, ferns).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct ClassifierArg(pub ClassifierKind);

    impl ValueEnum for ClassifierArg {
        fn value_variants<'a>() -> &'a [Self] {
            const V: [ClassifierArg; 7] = [
                ClassifierArg(ClassifierKind::Svm),
                ClassifierArg(ClassifierKind::Mlp),
                ClassifierArg(ClassifierKind::Knn),
                ClassifierArg(ClassifierKind::Pnn),
                ClassifierArg(ClassifierKind::Gmm),
                ClassifierArg(ClassifierKind::Forest),
                ClassifierArg(ClassifierKind::Ferns),
            ];
            &V
        }

        fn to_possible_value(&self) -> Option<PossibleValue> {
            Some(PossibleValue::new(self.0.name()))
        }
    }

    impl From<ClassifierArg> for ClassifierKind {
        fn from(a: ClassifierArg) -> Self {
            a.0
        }
    }

    /// An item of a `--classifier` list (`gmm,mlp`, or `all` for every kind).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum ClassifierItem {
        /// One kind.
        Kind(ClassifierKind),
        /// Every kind, in the dissertation's table order.
        All,
    }

    impl ValueEnum for ClassifierItem {
        fn value_variants<'a>() -> &'a [Self] {
            const V: [ClassifierItem; 8] = [
                ClassifierItem::Kind(ClassifierKind::Svm),
                ClassifierItem::Kind(ClassifierKind::Mlp),
                ClassifierItem::Kind(ClassifierKind::Knn),
                ClassifierItem::Kind(ClassifierKind::Pnn),
                ClassifierItem::Kind(ClassifierKind::Gmm),
                ClassifierItem::Kind(ClassifierKind::Forest),
                ClassifierItem::Kind(ClassifierKind::Ferns),
                ClassifierItem::All,
            ];
            &V
        }

        fn to_possible_value(&self) -> Option<PossibleValue> {
            Some(match self {
                ClassifierItem::Kind(k) => PossibleValue::new(k.name()),
                ClassifierItem::All => PossibleValue::new("all").help("every kind"),
            })
        }
    }

    /// The kinds of a `--classifier` list, in the order given (as
    /// `ClassifierKind::parse_list` reads the same text): `all` alone is every
    /// kind.
    pub fn classifiers_of(list: &[ClassifierItem]) -> anyhow::Result<Vec<ClassifierKind>> {
        if list == [ClassifierItem::All] {
            return Ok(ClassifierKind::ALL.to_vec());
        }
        list.iter()
            .map(|c| match c {
                ClassifierItem::Kind(k) => Ok(*k),
                ClassifierItem::All => anyhow::bail!(
                    "--classifier: `all` stands for every kind on its own; list {} kinds instead",
                    list.len()
                ),
            })
            .collect()
    }

    /// `--grid`: the hyper-parameter grid of a search.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
    pub enum GridArg {
        /// The documented coarser grid.
        Default,
        /// The dissertation's §5.4.1 grid.
        Full,
    }

    impl From<GridArg> for Grid {
        fn from(g: GridArg) -> Self {
            match g {
                GridArg::Default => Grid::Default,
                GridArg::Full => Grid::Full,
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn spellings_are_the_library_names() {
            for (arg, kind) in ClassifierArg::value_variants()
                .iter()
                .zip(ClassifierKind::ALL)
            {
                let name = arg.to_possible_value().map(|v| v.get_name().to_owned());
                assert_eq!(name.as_deref(), Some(kind.name()));
                assert_eq!(ClassifierKind::from(*arg), kind);
                assert_eq!(ClassifierArg::from_str(kind.name(), false), Ok(*arg));
            }
            for g in GridArg::value_variants() {
                let name = g.to_possible_value().map(|v| v.get_name().to_owned());
                assert_eq!(name.as_deref().map(str::parse), Some(Ok(Grid::from(*g))));
            }
        }

        #[test]
        fn lists_read_as_parse_list_reads_them() {
            let item = |s: &str| ClassifierItem::from_str(s, false).unwrap();
            for text in ["all", "gmm,mlp,forest,svm", "svm", "knn,knn"] {
                let list: Vec<ClassifierItem> = text.split(',').map(item).collect();
                assert_eq!(
                    classifiers_of(&list).unwrap(),
                    ClassifierKind::parse_list(text).unwrap(),
                    "{text}"
                );
            }
            let e = classifiers_of(&[item("svm"), item("all")]).unwrap_err();
            assert!(e.to_string().contains("2 kinds"), "{e}");
            assert!(ClassifierItem::from_str("lda", false).is_err());
        }
    }
}

#[cfg(feature = "cluster")]
pub use cluster::{InitArg, KMethodArg};

#[cfg(feature = "cluster")]
mod cluster {
    use super::*;
    use terrain_cluster::Init;
    use terrain_cluster::k_estimation::KMethod;

    /// `--k-method`: a k-estimation method of Ch. 9, by the library's name
    /// (bic, xmeans, gmeans, pgmeans, consensus-ari, consensus-ami).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct KMethodArg(pub KMethod);

    impl ValueEnum for KMethodArg {
        fn value_variants<'a>() -> &'a [Self] {
            const V: [KMethodArg; 6] = [
                KMethodArg(KMethod::ALL[0]),
                KMethodArg(KMethod::ALL[1]),
                KMethodArg(KMethod::ALL[2]),
                KMethodArg(KMethod::ALL[3]),
                KMethodArg(KMethod::ALL[4]),
                KMethodArg(KMethod::ALL[5]),
            ];
            &V
        }

        fn to_possible_value(&self) -> Option<PossibleValue> {
            Some(PossibleValue::new(self.0.name()))
        }
    }

    impl From<KMethodArg> for KMethod {
        fn from(a: KMethodArg) -> Self {
            a.0
        }
    }

    /// `--init`: the initialisation of GMM-EM / MRF-EM (Ch. 7).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
    pub enum InitArg {
        /// PDDP + 2-component MRF, the thesis's best.
        #[value(name = "pca-mrf")]
        PcaMrf,
        /// PDDP + 2-component GMM.
        #[value(name = "pca-gmm")]
        PcaGmm,
        /// PDDP + 2-means.
        #[value(name = "pca-kmeans")]
        PcaKMeans,
        /// Plain PDDP.
        #[value(name = "pca")]
        Pca,
        /// Seeded k-means.
        #[value(name = "kmeans")]
        KMeans,
        /// Random rows as means.
        #[value(name = "random")]
        Random,
    }

    impl InitArg {
        /// The command-line name.
        pub fn name(self) -> &'static str {
            match self {
                InitArg::PcaMrf => "pca-mrf",
                InitArg::PcaGmm => "pca-gmm",
                InitArg::PcaKMeans => "pca-kmeans",
                InitArg::Pca => "pca",
                InitArg::KMeans => "kmeans",
                InitArg::Random => "random",
            }
        }
    }

    impl From<InitArg> for Init {
        fn from(a: InitArg) -> Self {
            match a {
                InitArg::PcaMrf => Init::PcaMrf,
                InitArg::PcaGmm => Init::PcaGmm,
                InitArg::PcaKMeans => Init::PcaKMeans,
                InitArg::Pca => Init::Pca,
                InitArg::KMeans => Init::KMeans,
                InitArg::Random => Init::Random,
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn spellings_are_the_library_names() {
            for (arg, m) in KMethodArg::value_variants().iter().zip(KMethod::ALL) {
                assert_eq!(
                    arg.to_possible_value().map(|v| v.get_name().to_owned()),
                    Some(m.name().to_owned())
                );
                assert_eq!(KMethod::from(*arg), m);
            }
            for a in InitArg::value_variants() {
                let name = a.to_possible_value().map(|v| v.get_name().to_owned());
                assert_eq!(name.as_deref(), Some(a.name()));
                assert_eq!(InitArg::from_str(a.name(), false), Ok(*a));
            }
            assert!(InitArg::from_str("pca_mrf", false).is_err());
        }
    }
}
